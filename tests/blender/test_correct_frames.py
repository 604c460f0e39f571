"""Hand-correcting frames on the sample scan: a handle moved at one frame pins its target vertex
and re-solves that frame alone (undo gives the old key back), a muted handle solves exactly as a
fresh solve without its track, the edits survive save and reopen, the blend window falls off,
a gap is rebuilt from its neighbours and an added handle pins its vertex.

The tracks are synthetic (the ground-truth surface of the sample at known vertices, a few mm off
it, with random confidences), so no tracking is needed and the answers are known."""

import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402
import sample_tracks  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_addon()
from meshcap import _core  # noqa: E402
from meshcap.blender import handles, track_store  # noqa: E402
from meshcap.core import bake, edits  # noqa: E402

FRAMES = 12
GROUND_TRUTH = sample_tracks.ground_truth(harness.SAMPLE, FRAMES)
BAD_FRAMES = (4, 8)  # capture frames [4, 8) of the corrupted track
WORK = tempfile.mkdtemp(prefix="meshcap_correct_")


def _tracks(corrupt=None):
    return sample_tracks.make_tracks(GROUND_TRUTH, corrupt=corrupt, bad_frames=BAD_FRAMES)


def _baked_scene(corrupt=False, contour=False, rigid_iterations=0, preserve_volume=False):
    """A baked scene with handles; with `corrupt`, the constraint furthest along +x (a hand) is
    corrupted over BAD_FRAMES (the selection only sees frame 0, so it does not change). The
    contour fit is off unless asked: these tests compare solves exactly, and the fit's discrete
    rim decisions would turn rounding into tenths of a millimetre."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    settings = scene.meshcap
    settings.capture_dir = harness.SAMPLE
    settings.contour = contour
    settings.rigid_iterations, settings.preserve_volume = rigid_iterations, preserve_volume
    assert bpy.ops.meshcap.import_scan(
        filepath=os.path.join(harness.SAMPLE, "scan.obj")) == {"FINISHED"}
    tracks, ids = _tracks()
    settings.t_dist = 0.12
    track_store.store(scene, tracks)
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    bad = None
    if corrupt:
        chosen = list(track_store.tracks_object()["meshcap_constraints"])
        bad = max(chosen, key=lambda n: GROUND_TRUTH[0][ids[n], 0])
        tracks, _ = _tracks(bad)
        track_store.store(scene, tracks)
        assert bpy.ops.meshcap.bake() == {"FINISHED"}
        assert list(track_store.tracks_object()["meshcap_constraints"]) == chosen
    assert bpy.ops.meshcap.create_handles() == {"FINISHED"}
    handles.clear_cache()
    return scene, tracks, bad


def _keys(scan):
    """{key name: float32 #V*3} of every MeshCap shape key."""
    out = {}
    for block in scan.data.shape_keys.key_blocks:
        if bake.is_meshcap_key(block.name):
            co = np.empty(len(block.data) * 3, dtype=np.float32)
            block.data.foreach_get("co", co)
            out[block.name] = co
    return out


def _world(scan, keys, frame):
    local = keys[bake.key_name(frame)].reshape(-1, 3).astype(np.float64)
    M = np.array(scan.matrix_world)
    return local @ M[:3, :3].T + M[:3, 3]


def _move(obj, blender_frame, delta):
    bpy.context.scene.frame_set(blender_frame)
    obj.location = np.array(obj.location) + np.asarray(delta)
    obj.keyframe_insert("location", frame=blender_frame)


def test_resolving_unedited_frames_reproduces_the_bake():
    scene, _, _ = _baked_scene()
    scan = scene.meshcap.scan
    baked = _keys(scan)
    assert bpy.ops.meshcap.resolve(mode="ALL") == {"FINISHED"}
    again = _keys(scan)
    worst = max(float(np.abs(again[k] - baked[k]).max()) for k in baked)
    print(f"MeshCap test: re-solve of unedited frames vs the bake: {worst:.2e} m")
    assert worst < 1e-6, worst


def test_resolving_uses_the_bakes_rigid_rounds_and_volume_scale():
    plain = _keys(_baked_scene()[0].meshcap.scan)
    scene, _, _ = _baked_scene(rigid_iterations=2, preserve_volume=True)
    scan = scene.meshcap.scan
    baked = _keys(scan)
    # The options reach the bake: its frames differ from the paper's solve.
    moved = max(float(np.abs(baked[k] - plain[k]).max()) for k in baked)
    # Settings changed after the bake: the re-solve still uses the bake's deformer.
    scene.meshcap.rigid_iterations, scene.meshcap.preserve_volume = 0, False
    assert bpy.ops.meshcap.resolve(mode="ALL") == {"FINISHED"}
    again = _keys(scan)
    worst = max(float(np.abs(again[k] - baked[k]).max()) for k in baked)
    print(f"MeshCap test: rigid + volume bake vs the paper's: {moved:.2e} m; its re-solve vs "
          f"itself: {worst:.2e} m")
    assert moved > 1e-3, moved
    assert worst < 1e-6, worst


def _resolve_all_against(scan, baked):
    """Re-solves every frame; the mean (over frames) of the mean vertex distance to `baked`,
    and the largest coordinate difference."""
    assert bpy.ops.meshcap.resolve(mode="ALL") == {"FINISHED"}
    again = _keys(scan)
    mean = np.mean([np.linalg.norm((again[k] - baked[k]).reshape(-1, 3), axis=1).mean()
                    for k in baked])
    return mean, max(float(np.abs(again[k] - baked[k]).max()) for k in baked)


def test_resolving_applies_the_contour_fit_as_the_bake_did():
    scene, _, _ = _baked_scene(contour=True)
    scan = scene.meshcap.scan
    mean, worst = _resolve_all_against(scan, _keys(scan))
    print(f"MeshCap test: contour-fitted re-solve vs the bake: mean {mean:.2e} m, "
          f"max {worst:.2e} m")
    # Without the fit on the re-solve they would differ by centimetres (the fit's own size).
    assert mean < 2e-5 and worst < 2e-3, (mean, worst)


def test_resolving_fits_the_silhouettes_the_bake_fitted():
    scene, _, _ = _baked_scene(contour=True)
    scan = scene.meshcap.scan
    baked = _keys(scan)
    stored = track_store.tracks_object()
    assert abs(stored["meshcap_recover_depth"] - 0.04) < 1e-6  # the default, kept
    # Recover Soles turned off after the bake: the re-solve still fits the bake's silhouettes.
    scene.meshcap.recover_depth = 0.0
    mean, worst = _resolve_all_against(scan, baked)
    # A bake that did not store it (before session 12) is fitted to the panel's silhouettes.
    del stored["meshcap_recover_depth"]
    panel, _ = _resolve_all_against(scan, baked)
    print(f"MeshCap test: re-solve with the bake's silhouettes vs the bake: mean {mean:.2e} m; "
          f"with the panel's (colour alone) {panel:.2e} m")
    assert mean < 2e-5 and worst < 2e-3, (mean, worst)
    assert panel > 5 * max(mean, 1e-6), (mean, panel)


def test_resolving_restores_the_volume_after_the_contour_fit_as_the_bake_did():
    scene, _, _ = _baked_scene(contour=True, rigid_iterations=3, preserve_volume=True)
    scan = scene.meshcap.scan
    baked = _keys(scan)
    stored = track_store.tracks_object()
    assert stored["meshcap_contour_track_weight"] == 0.5  # the native default, kept with the bake
    proxy_default = _core.defaults()["contour_proxy_vertices"]
    assert stored["meshcap_contour_proxy_vertices"] == proxy_default  # the native default
    assert stored["meshcap_twist_planarity"] == _core.defaults()["twist_planarity"]
    assert stored["meshcap_contour_iterations"] == _core.defaults()["contour_iterations"]
    mean, worst = _resolve_all_against(scan, baked)
    # A bake from before the volume was restored after the fit re-solves without it.
    stored["meshcap_restore_volume_after_contour"] = False
    unrestored, _ = _resolve_all_against(scan, baked)
    # One from before the weight was stored re-solves with the weight it had (2).
    stored["meshcap_restore_volume_after_contour"] = True
    del stored["meshcap_contour_track_weight"]
    older_weight, _ = _resolve_all_against(scan, baked)
    # The stored proxy size is the one the re-solve uses (6000: more than the sample's 2,338
    # welded vertices, so the whole scan, as a bake of sessions 8-9 fitted it).
    stored["meshcap_contour_track_weight"] = 0.5
    stored["meshcap_contour_proxy_vertices"] = 6000
    proxy, _ = _resolve_all_against(scan, baked)
    # One from before the twist damping re-solves with the full Kabsch rotations.
    stored["meshcap_contour_proxy_vertices"] = proxy_default
    twist = stored["meshcap_twist_planarity"]
    del stored["meshcap_twist_planarity"]
    undamped, _ = _resolve_all_against(scan, baked)
    stored["meshcap_twist_planarity"] = twist
    # One from before the rounds were stored re-solves with the 2 rounds it did.
    rounds = stored["meshcap_contour_iterations"]
    del stored["meshcap_contour_iterations"]
    two_rounds, _ = _resolve_all_against(scan, baked)
    stored["meshcap_contour_iterations"] = rounds
    print(f"MeshCap test: volume-restored re-solve vs the bake: mean {mean:.2e} m, max "
          f"{worst:.2e} m; without the restore {unrestored:.2e} m; at weight 2 {older_weight:.2e} m; "
          f"on the whole scan {proxy:.2e} m; without the twist damping {undamped:.2e} m; "
          f"with 2 contour rounds {two_rounds:.2e} m")
    assert mean < 2e-5 and worst < 2e-3, (mean, worst)
    assert unrestored > 5 * max(mean, 1e-6), (mean, unrestored)
    assert older_weight > 5 * max(mean, 1e-6), (mean, older_weight)
    assert proxy > 5 * max(mean, 1e-6), (mean, proxy)
    assert undamped > 5 * max(mean, 1e-6), (mean, undamped)
    assert two_rounds > 5 * max(mean, 1e-6), (mean, two_rounds)


def test_moved_handle_pins_its_vertex_on_that_frame_only_and_undo_restores_it():
    scene, _, _ = _baked_scene()
    scan = scene.meshcap.scan
    offset = scene.meshcap.frame_offset
    k = 5
    handle = handles.handle_objects()[3]
    name, vertex = handle.name, int(handle["meshcap_vertex"])
    before = _keys(scan)
    _move(handle, k + offset, (0.05, 0.0, 0.0))
    target = np.array(handle.location)
    bpy.ops.ed.undo_push(message="move handle")
    # undo=True: the call pushes the operator's own undo step, as a click on the button does.
    assert bpy.ops.meshcap.resolve("EXEC_DEFAULT", True, mode="CURRENT") == {"FINISHED"}
    after = _keys(scan)
    distance = float(np.linalg.norm(_world(scan, after, k)[vertex] - target))
    moved = float(np.linalg.norm(_world(scan, after, k)[vertex] - _world(scan, before, k)[vertex]))
    print(f"MeshCap test: target vertex {distance * 1000:.3f} mm from the handle "
          f"(moved {moved * 100:.2f} cm)")
    assert distance < 1e-3, distance
    assert moved > 0.04, moved
    for key in before:
        if key != bake.key_name(k):
            assert np.array_equal(before[key], after[key]), key
    # Undo takes back the re-solve, not the edit before it.
    bpy.ops.ed.undo()
    scan = bpy.context.scene.meshcap.scan
    undone = _keys(scan)
    assert np.array_equal(undone[bake.key_name(k)], before[bake.key_name(k)])
    handle = bpy.data.objects[name]
    curve = [c for c in handle.animation_data.action.fcurves
             if c.data_path == "location" and c.array_index == 0][0]
    assert abs(curve.evaluate(k + offset) - target[0]) < 1e-6
    bpy.ops.ed.redo()
    assert np.array_equal(_keys(bpy.context.scene.meshcap.scan)[bake.key_name(k)],
                          after[bake.key_name(k)])


def test_moved_handle_stays_on_its_handle_with_the_contour_fit():
    # The default bake fits the outlines after the solve; that fit held an edited vertex only
    # as softly as a tracked one, and pulled it 27 mm off a handle moved 6 cm.
    scene, _, _ = _baked_scene(contour=True)
    scan = scene.meshcap.scan
    offset = scene.meshcap.frame_offset
    k = 8
    handle = handles.handle_objects()[5]
    vertex = int(handle["meshcap_vertex"])
    before = _keys(scan)
    _move(handle, k + offset, (0.06, 0.0, 0.0))
    target = np.array(handle.location)
    assert bpy.ops.meshcap.resolve(mode="CURRENT") == {"FINISHED"}
    after = _world(scan, _keys(scan), k)
    distance = float(np.linalg.norm(after[vertex] - target))
    moved = float(np.linalg.norm(after[vertex] - _world(scan, before, k)[vertex]))
    print(f"MeshCap test: contour fit on, target vertex {distance * 1000:.3f} mm from the "
          f"handle (moved {moved * 100:.2f} cm)")
    assert distance < 1e-3, distance
    assert moved > 0.05, moved


def test_muted_handle_solves_like_a_fresh_solve_without_its_track():
    scene, tracks, hand = _baked_scene(corrupt=True)
    scan = scene.meshcap.scan
    offset = scene.meshcap.frame_offset
    objects = handles.handle_objects()
    bad = [o for o in objects if int(o["meshcap_track"]) == hand]
    before = _keys(scan)
    for obj in bpy.context.selected_objects:
        obj.select_set(False)
    bad[0].select_set(True)
    edit = scene.meshcap_edit
    edit.frame_first, edit.frame_last = BAD_FRAMES[0] + offset, BAD_FRAMES[1] - 1 + offset
    assert bpy.ops.meshcap.mute_handles(mute=True) == {"FINISHED"}
    assert bpy.ops.meshcap.resolve(mode="RANGE") == {"FINISHED"}
    after = _keys(scan)

    # The fresh solve: a deformer factored without the track, the bake's weighting.
    V, F = handles.pipeline_ops.scan_arrays(scan)
    others = [o for o in objects if o != bad[0]]
    chosen = [int(o["meshcap_track"]) for o in others]
    options = _core.DeformOptions()
    options.weight = scene.meshcap.weight
    options.twist_planarity = track_store.tracks_object()["meshcap_twist_planarity"]
    fresh = _core.LaplacianDeformer(options)
    fresh.precompute(V, F, [int(o["meshcap_vertex"]) for o in others],
                     tracks["positions"][0, chosen].astype(np.float64))
    worst, gain = 0.0, []
    for frame in range(*BAD_FRAMES):
        expected = fresh.solve(tracks["positions"][frame, chosen], tracks["confidence"][frame, chosen])
        got = _world(scan, after, frame).astype(np.float32)
        worst = max(worst, float(np.abs(got - expected).max()))
        truth = GROUND_TRUTH[frame]
        gain.append(np.abs(_world(scan, before, frame) - truth).max()
                    - np.abs(got - truth).max())
    print(f"MeshCap test: muted vs fresh solve {worst:.2e} m; worst-vertex error reduced by "
          f"{1000 * min(gain):.1f}..{1000 * max(gain):.1f} mm")
    assert worst < 1e-6, worst
    assert min(gain) > 0.01, gain
    for frame in range(FRAMES):
        if not BAD_FRAMES[0] <= frame < BAD_FRAMES[1]:
            assert np.array_equal(before[bake.key_name(frame)], after[bake.key_name(frame)])


def test_edits_survive_save_and_reopen_and_resolve_the_same():
    scene, _, _ = _baked_scene()
    offset = scene.meshcap.frame_offset
    objects = handles.handle_objects()
    _move(objects[0], 3 + offset, (0.0, 0.0, 0.04))
    objects[1].select_set(True)
    scene.meshcap_edit.frame_first, scene.meshcap_edit.frame_last = 6 + offset, 8 + offset
    scene.meshcap_edit.blend_window = 2
    handles.set_muted(objects[1], 6, 9)
    assert bpy.ops.meshcap.resolve(mode="EDITED") == {"FINISHED"}
    assert scene.meshcap_edit.last_solve_frames == 8  # 1..5 around the edit, 6..8 muted
    # Two factorisations kept: all handles, and all but the muted one.
    assert len(handles._DEFORMERS) == 2, len(handles._DEFORMERS)
    assert bpy.ops.meshcap.resolve(mode="CURRENT") == {"FINISHED"}
    assert len(handles._DEFORMERS) == 2
    solved = _keys(scene.meshcap.scan)
    path = os.path.join(WORK, "edited.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    # The panel's "1 frame in 12 ms" is this session's: it stays after the save, not in the file.
    assert scene.meshcap_edit.last_solve_frames == 1
    bpy.ops.wm.read_homefile(use_empty=True)
    handles.clear_cache()
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    assert scene.meshcap_edit.last_solve_frames == 0
    assert scene.meshcap_edit.last_solve_ms == 0
    assert scene.meshcap_edit.blend_window == 2
    assert list(handles.handle_objects()[1]["meshcap_muted"]) == [6, 9]
    assert bpy.ops.meshcap.resolve(mode="EDITED") == {"FINISHED"}
    again = _keys(scene.meshcap.scan)
    for key in solved:
        assert np.array_equal(solved[key], again[key]), key


def test_blend_window_falls_off_around_an_edit():
    scene, _, _ = _baked_scene()
    scan = scene.meshcap.scan
    offset = scene.meshcap.frame_offset
    handle = handles.handle_objects()[5]
    vertex = int(handle["meshcap_vertex"])
    before = _keys(scan)
    scene.meshcap_edit.blend_window = 3
    k = 6
    _move(handle, k + offset, (0.0, 0.05, 0.0))
    assert bpy.ops.meshcap.resolve(mode="EDITED") == {"FINISHED"}
    after = _keys(scan)
    shift = [float(np.linalg.norm(_world(scan, after, f)[vertex] - _world(scan, before, f)[vertex]))
             for f in range(FRAMES)]
    print("MeshCap test: blend window, target vertex shift per frame [cm]:",
          " ".join(f"{100 * s:.2f}" for s in shift))
    assert shift[k] > 0.045
    for d in (1, 2, 3):
        assert shift[k] > shift[k - d] > 0.0 and shift[k] > shift[k + d] > 0.0
        if d > 1:
            assert shift[k - d] < shift[k - d + 1] and shift[k + d] < shift[k + d - 1]
    for f in list(range(0, k - 3)) + list(range(k + 4, FRAMES)):
        assert shift[f] == 0.0, (f, shift[f])


def test_interpolated_gap_follows_the_neighbours():
    scene, _, _ = _baked_scene(corrupt=True)
    scan = scene.meshcap.scan
    offset = scene.meshcap.frame_offset
    before = _keys(scan)
    edit = scene.meshcap_edit
    edit.frame_first, edit.frame_last = BAD_FRAMES[0] + offset, BAD_FRAMES[1] - 1 + offset
    assert bpy.ops.meshcap.interpolate_gaps() == {"FINISHED"}
    after = _keys(scan)
    obj = handles.handle_objects()[0]
    curves = sorted([c for c in obj.animation_data.action.fcurves if c.data_path == "location"],
                    key=lambda c: c.array_index)
    a, b = BAD_FRAMES[0] - 1, BAD_FRAMES[1]
    for frame in range(*BAD_FRAMES):
        s = (frame - a) / (b - a)
        for c in curves:
            expected = (1 - s) * c.evaluate(a + offset) + s * c.evaluate(b + offset)
            assert abs(c.evaluate(frame + offset) - expected) < 1e-6
    errors = []
    for frame in range(*BAD_FRAMES):
        truth = GROUND_TRUTH[frame]
        errors.append((np.abs(_world(scan, before, frame) - truth).max(),
                       np.abs(_world(scan, after, frame) - truth).max()))
    print("MeshCap test: gap frames, worst-vertex error before/after [mm]:",
          " ".join(f"{1000 * x:.1f}/{1000 * y:.1f}" for x, y in errors))
    assert all(y < x - 0.01 for x, y in errors), errors
    for frame in range(FRAMES):
        if not BAD_FRAMES[0] <= frame < BAD_FRAMES[1]:
            assert np.array_equal(before[bake.key_name(frame)], after[bake.key_name(frame)])


def test_added_handle_pins_its_vertex_and_removed_handle_is_gone():
    scene, _, _ = _baked_scene()
    scan = scene.meshcap.scan
    offset = scene.meshcap.frame_offset
    used = {int(o["meshcap_vertex"]) for o in handles.handle_objects()}
    vertex = next(v for v in range(0, len(scan.data.vertices), 97) if v not in used)
    k = 2
    scene.frame_set(k + offset)
    assert bpy.ops.meshcap.add_handle(vertex=vertex) == {"FINISHED"}
    added = bpy.context.active_object
    _move(added, k + offset, (0.0, -0.03, 0.0))
    target = np.array(added.location)
    assert bpy.ops.meshcap.resolve(mode="CURRENT") == {"FINISHED"}
    distance = float(np.linalg.norm(_world(scan, _keys(scan), k)[vertex] - target))
    print(f"MeshCap test: added handle, vertex {1000 * distance:.3f} mm from it")
    assert distance < 1e-3, distance
    # Drawn as an edit on its keyed frame; elsewhere it constrains nothing: grey, and no line.
    objects = handles.handle_objects()
    line = bpy.data.objects[handles.LINKS].data.splines[objects.index(added)]
    for frame, colour, drawn in ((k, handles.EDITED_COLOUR, True),
                                 (k + 3, handles.MUTED_COLOUR, False)):
        scene.frame_set(frame + offset)
        handles.update_display(scene)
        assert np.allclose(added.color, colour), (frame, tuple(added.color))
        length = np.linalg.norm(np.array(line.points[0].co) - np.array(line.points[1].co))
        assert (length > 1e-4) == drawn, (frame, length)
    scene.frame_set(k + offset)
    error = harness.error_of(bpy.ops.meshcap.add_handle, vertex=vertex)
    assert "already has a handle" in error, error
    count = len(handles.handle_objects())
    for obj in bpy.context.selected_objects:
        obj.select_set(False)
    added.select_set(True)
    assert bpy.ops.meshcap.remove_handles() == {"FINISHED"}
    assert len(handles.handle_objects()) == count - 1
    assert vertex not in {int(o["meshcap_vertex"]) for o in handles.handle_objects()}


def test_added_handle_sits_on_its_vertex_under_topology_changing_modifiers():
    # The handle was placed at the evaluated mesh's vertex of that index: under a Subdivision
    # Surface (added for rendering) another point, under a Decimate a refused index.
    scene, _, _ = _baked_scene()
    scan = scene.meshcap.scan
    offset, k = scene.meshcap.frame_offset, 3
    scene.frame_set(k + offset)
    used = {int(o["meshcap_vertex"]) for o in handles.handle_objects()}
    count = len(scan.data.vertices)
    free = [v for v in range(count - 1, 0, -53) if v not in used]
    subdivision = scan.modifiers.new("Render smooth", "SUBSURF")
    decimate = scan.modifiers.new("Lighter", "DECIMATE")
    decimate.ratio = 0.3
    try:
        for vertex in free[:2]:
            assert bpy.ops.meshcap.add_handle(vertex=vertex) == {"FINISHED"}
            added = bpy.context.active_object
            keyed = _world(scan, _keys(scan), k)[vertex]
            distance = float(np.linalg.norm(np.array(added.location) - keyed))
            print(f"MeshCap test: handle added under Subdivision + Decimate, "
                  f"{distance:.2e} m from its keyed vertex")
            assert distance < 1e-5, distance
        assert subdivision.show_viewport and decimate.show_viewport  # left as they were
    finally:
        scan.modifiers.remove(decimate)
        scan.modifiers.remove(subdivision)


def _refused(operator, expected, **kwargs):
    error = harness.error_of(operator, **kwargs)
    assert expected in error, error


def test_removing_a_handle_leaves_the_others_unedited():
    # A carried position depends on its neighbours: the remaining handles' tracked positions
    # must stay the bake's (their keys), or every frame where they were carried reads as edited.
    scene, tracks, _ = _baked_scene()
    chosen = list(track_store.tracks_object()["meshcap_constraints"])
    # Every fourth constraint's track ends after row 5 (the bake then chooses others over time
    # as well; some of the ended ones stay).
    for track in chosen[::4]:
        tracks["positions"][6:, track] = np.nan
        tracks["confidence"][6:, track] = 0.0
    track_store.store(scene, tracks)
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    tracks_obj = track_store.tracks_object()
    chosen = list(tracks_obj["meshcap_constraints"])
    assert bpy.ops.meshcap.create_handles() == {"FINISHED"}
    carry = handles.baked_carry_radius(tracks_obj)
    assert carry == _core.defaults()["carry_radius"] > 0
    whole, _, _ = edits.held_tracks(tracks["positions"], tracks["confidence"], chosen, 0.0,
                                    carry_radius=carry)
    shift = {}
    for k, track in enumerate(chosen):  # which removal moves another's carried position most
        rest = chosen[:k] + chosen[k + 1:]
        without, _, _ = edits.held_tracks(tracks["positions"], tracks["confidence"], rest, 0.0,
                                          carry_radius=carry)
        shift[track] = float(np.abs(without - np.delete(whole, k, axis=1)).max())
    # A handle whose track ended is not drawn as edited where it is carried.
    ended = [o for o in handles.handle_objects()
             if np.isnan(tracks["positions"][-1, int(o["meshcap_track"])]).any()]
    assert ended
    scene.frame_set(scene.meshcap.frame_offset + int(tracks["frames"][-1]))
    handles.update_display(scene)
    assert not any(np.allclose(o.color, handles.EDITED_COLOUR) for o in ended)
    gone = max(shift, key=shift.get)
    assert shift[gone] > 1e-3, shift[gone]  # the case the test is about
    for obj in handles.handle_objects():
        obj.select_set(int(obj["meshcap_track"]) == gone)
    assert bpy.ops.meshcap.remove_handles() == {"FINISHED"}
    state, _, _ = handles.read_state(scene)
    edited = [h.name for h in state if h.edited().any()]
    print(f"MeshCap test: removing track {gone} moved another's carried position by "
          f"{shift[gone] * 1000:.1f} mm; edited handles after: {len(edited)}")
    assert not edited, edited


def test_a_failed_interpolation_changes_nothing():
    scene, _, _ = _baked_scene()
    scan = scene.meshcap.scan
    offset = scene.meshcap.frame_offset
    edit = scene.meshcap_edit
    # Every handle muted on frames 6-7: the gap 6-7 has no constraint to solve with.
    for obj in handles.handle_objects():
        obj.select_set(True)
    edit.frame_first, edit.frame_last = 6 + offset, 7 + offset
    assert bpy.ops.meshcap.mute_handles(mute=True) == {"FINISHED"}
    before = _keys(scan)
    curves = {o.name: [(k.co[0], k.co[1]) for c in o.animation_data.action.fcurves
                       for k in c.keyframe_points] for o in handles.handle_objects()}
    _refused(bpy.ops.meshcap.interpolate_gaps, "every handle is muted")
    assert list(track_store.tracks_object().get("meshcap_bad", [])) == []
    assert curves == {o.name: [(k.co[0], k.co[1]) for c in o.animation_data.action.fcurves
                               for k in c.keyframe_points] for o in handles.handle_objects()}
    after = _keys(scan)
    assert all(np.array_equal(before[k], after[k]) for k in before)


def test_a_changed_frame_offset_or_a_pc2_bake_is_refused_with_what_to_do():
    scene, _, _ = _baked_scene()
    settings = scene.meshcap
    settings.frame_offset += 1
    _refused(bpy.ops.meshcap.resolve, "Frame Offset is", mode="ALL")
    _refused(bpy.ops.meshcap.create_handles, "set it back, or Bake again")
    settings.frame_offset -= 1
    assert bpy.ops.meshcap.resolve(mode="CURRENT") == {"FINISHED"}
    settings.bake_mode, settings.pc2_path = "MESH_CACHE", os.path.join(WORK, "offset.pc2")
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    _refused(bpy.ops.meshcap.resolve, "hand correction edits shape keys", mode="ALL")
    settings.bake_mode = "SHAPE_KEYS"


def test_handles_follow_a_frame_offset_and_a_rebake_with_other_constraints_drops_them():
    scene, _, _ = _baked_scene()
    settings = scene.meshcap
    scan, offset, k = settings.scan, settings.frame_offset, 5
    assert track_store.tracks_object().hide_render  # a viewport aid, not in renders
    handle = handles.handle_objects()[3]
    _move(handle, k + offset, (0.05, 0.0, 0.0))
    assert bpy.ops.meshcap.resolve(mode="CURRENT") == {"FINISHED"}
    edited = _world(scan, _keys(scan), k)
    # Frame Offset + 9 and Bake (the same constraints): the handles kept their edit, on the
    # capture frame it was made on; Re-solve All gives that frame back as it was edited. The
    # keys used to stay behind, so every frame was solved with another frame's handles.
    settings.frame_offset = offset + 9
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    assert len(handles.handle_objects()) == len(track_store.tracks_object()["meshcap_constraints"])
    keyed = [k.co[0] for c in handle.animation_data.action.fcurves for k in c.keyframe_points]
    assert min(keyed) == offset + 9, min(keyed)
    assert bpy.ops.meshcap.resolve(mode="ALL") == {"FINISHED"}
    again = _world(scan, _keys(scan), k)
    print(f"MeshCap test: edited frame after Frame Offset + 9 and a re-bake: "
          f"{np.abs(again - edited).max() * 1000:.4f} mm from the edit")
    assert np.abs(again - edited).max() < 1e-5
    # A bake with other constraints: the handles belong to the previous set and go.
    settings.t_dist = 0.10
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    assert not handles.handle_objects()


class _Reports:
    """Stands in for an operator's self: collects its reports (an INFO report does not reach a
    Python caller)."""

    def __init__(self):
        self.lines = []

    def report(self, kind, text):
        self.lines.append((set(kind), text))


def test_a_rebake_with_the_same_constraints_keeps_the_edits_on_its_keys():
    # The handles and their keys stayed, but the new shape keys were the bake's own: the edit
    # was gone from the animation until Re-solve Edited was run again.
    plain = _keys(_baked_scene(rigid_iterations=2)[0].meshcap.scan)
    scene, _, _ = _baked_scene()
    settings = scene.meshcap
    scan, offset, k = settings.scan, settings.frame_offset, 5
    handle = handles.handle_objects()[3]
    vertex = int(handle["meshcap_vertex"])
    _move(handle, k + offset, (0.05, 0.0, 0.0))
    target = np.array(handle.location)
    assert bpy.ops.meshcap.resolve(mode="EDITED") == {"FINISHED"}
    edited = _keys(scan)
    # Bake again, nothing changed: the edited frame is as Re-solve Edited left it.
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    same = _keys(scan)
    unchanged = max(float(np.abs(same[key] - edited[key]).max()) for key in edited)
    # A deform setting changed (the constraints do not): the edit goes on the new bake.
    settings.rigid_iterations = 2
    reports = _Reports()
    assert handles.pipeline_ops.MESHCAP_OT_bake.execute(reports, bpy.context) == {"FINISHED"}
    assert len(handles.handle_objects()) == len(track_store.tracks_object()["meshcap_constraints"])
    rebaked = _keys(scan)
    distance = float(np.linalg.norm(_world(scan, rebaked, k)[vertex] - target))
    off_plain = float(np.linalg.norm(_world(scan, rebaked, k)[vertex]
                                     - _world(scan, plain, k)[vertex]))
    others = max(float(np.abs(rebaked[key] - plain[key]).max())
                 for key in plain if key != bake.key_name(k))
    # The same as Bake then Re-solve Edited.
    assert bpy.ops.meshcap.resolve(mode="EDITED") == {"FINISHED"}
    again = max(float(np.abs(_keys(scan)[key] - rebaked[key]).max()) for key in rebaked)
    print(f"MeshCap test: re-bake keeps the edit: unchanged settings {unchanged:.2e} m from the "
          f"edited keys; rigid rounds 2: vertex {1000 * distance:.3f} mm from the handle, "
          f"{100 * off_plain:.2f} cm from the plain bake, other frames {others:.2e} m from it, "
          f"Re-solve Edited after it {again:.2e} m; reports {reports.lines}")
    assert unchanged < 1e-6, unchanged
    assert distance < 1e-3, distance
    assert off_plain > 0.04, off_plain
    assert others < 1e-6, others
    assert again < 1e-6, again
    info = [text for kind, text in reports.lines if kind == {"INFO"}]
    assert len(info) == 1 and info[0].endswith("; kept the edits on 1 frame"), reports.lines


def test_a_rebake_gives_the_kept_handles_its_reference_positions():
    # A late trajectory's reference comes from the bake's association pass; a kept handle kept
    # the one of the bake that made it, which a re-bake with other settings may move.
    scene, _, _ = _baked_scene()
    handle = handles.handle_objects()[2]
    baked = np.array(handle["meshcap_reference"], dtype=np.float64)
    handle["meshcap_reference"] = (baked + 0.1).tolist()  # as a previous bake's
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    assert handles.handle_objects()[2] == handle
    stored = track_store.tracks_object()
    order = list(stored["meshcap_constraints"]).index(int(handle["meshcap_track"]))
    references = np.asarray(stored["meshcap_references"]).reshape(-1, 3)
    assert np.abs(np.array(handle["meshcap_reference"]) - references[order]).max() < 1e-7
    assert np.abs(np.array(handle["meshcap_reference"]) - baked).max() < 1e-7
    # The re-solve reads it: every unedited frame comes back as the bake made it (a stale
    # reference turned the handle's tree edges, 0.1 m off).
    _, largest = _resolve_all_against(scene.meshcap.scan, _keys(scene.meshcap.scan))
    assert largest < 1e-6, largest


def test_a_pc2_bake_says_that_the_edits_are_not_in_its_file():
    scene, _, _ = _baked_scene()
    settings = scene.meshcap
    handle = handles.handle_objects()[3]
    _move(handle, 5 + settings.frame_offset, (0.05, 0.0, 0.0))
    _move(handle, 7 + settings.frame_offset, (0.0, 0.05, 0.0))
    edited = len(handles.resolve(scene, "EDITED"))  # the frames Re-solve Edited changes
    assert edited >= 2, edited
    settings.bake_mode, settings.pc2_path = "MESH_CACHE", os.path.join(WORK, "edits.pc2")
    reports = _Reports()
    try:
        assert handles.pipeline_ops.MESHCAP_OT_bake.execute(reports, bpy.context) == {"FINISHED"}
        warnings = [text for kind, text in reports.lines if kind == {"WARNING"}]
        # Nothing edited on a PC2 bake: a second one says nothing.
        again = _Reports()
        assert handles.pipeline_ops.MESHCAP_OT_bake.execute(again, bpy.context) == {"FINISHED"}
    finally:
        settings.bake_mode = "SHAPE_KEYS"
    assert [text for text in warnings if "not in the PC2 file" in text] == [
        f"MeshCap: the handles' edits on {edited} frames are not in the PC2 file: hand correction "
        "works on a Shape Keys bake (Bake To: Shape Keys, then Bake)"], warnings
    # (The bake's own report names the earlier PC2 files it keeps: not this warning.)
    assert not [text for kind, text in again.lines if "not in the PC2 file" in text], again.lines


def test_a_handle_moved_but_not_keyed_is_named():
    scene, _, _ = _baked_scene()
    offset, k = scene.meshcap.frame_offset, 4
    scene.frame_set(k + offset)
    handle = handles.handle_objects()[2]
    assert handles.unkeyed_moves(scene) == []
    handle.location = np.array(handle.location) + np.array([0.05, 0.0, 0.0])
    assert handles.unkeyed_moves(scene) == [handle.name]
    before = _keys(scene.meshcap.scan)
    assert bpy.ops.meshcap.resolve(mode="CURRENT") == {"FINISHED"}  # and warns
    assert np.array_equal(_keys(scene.meshcap.scan)[bake.key_name(k)], before[bake.key_name(k)])
    handle.keyframe_insert("location", frame=k + offset)
    assert handles.unkeyed_moves(scene) == []


def test_a_rebake_names_a_handle_moved_but_not_keyed():
    # The re-bake re-solves the edits through Re-solve's path, but only Re-solve said so.
    scene, _, _ = _baked_scene()
    scene.frame_set(4 + scene.meshcap.frame_offset)
    handle = handles.handle_objects()[2]
    handle.location = np.array(handle.location) + np.array([0.05, 0.0, 0.0])
    reports = _Reports()
    assert handles.pipeline_ops.MESHCAP_OT_bake.execute(reports, bpy.context) == {"FINISHED"}
    warnings = [text for kind, text in reports.lines if kind == {"WARNING"}]
    assert warnings == [f"MeshCap: '{handle.name}' moved but not keyed at frame "
                        f"{scene.frame_current}: the move was not used (key it with I > "
                        "Location, then Re-solve)"], reports.lines


def test_a_save_during_a_track_does_not_disable_track():
    scene, _, _ = _baked_scene()
    scene.meshcap.running, scene.meshcap.status = True, "MeshCap: tracking"  # as saved mid-Track
    path = os.path.join(WORK, "mid_track.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    settings = bpy.context.scene.meshcap
    assert not settings.running and "saved while tracking" in settings.status
    assert bpy.ops.meshcap.track.poll()


def test_resolving_in_edit_mode_leaves_it_first_and_keeps_the_keys():
    scene, _, _ = _baked_scene()
    scan = scene.meshcap.scan
    baked = _keys(scan)
    bpy.context.view_layer.objects.active = scan
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.context.view_layer.objects.active = handles.handle_objects()[0]  # another is active
    assert scan.mode == "EDIT"
    assert bpy.ops.meshcap.resolve(mode="ALL") == {"FINISHED"}
    assert scan.mode == "OBJECT"
    again = _keys(scan)
    assert max(float(np.abs(again[k] - baked[k]).max()) for k in baked) < 1e-6


def test_a_handle_is_drawn_edited_as_soon_as_its_move_is_keyed():
    # The colours followed frame changes only: after G and I the handle stayed green.
    scene, _, _ = _baked_scene()
    frame = 5 + scene.meshcap.frame_offset
    scene.frame_set(frame)
    handle = handles.handle_objects()[3]
    tracked_colour, tracked = tuple(handle.color), np.array(handle.location)
    assert not np.allclose(tracked_colour, handles.EDITED_COLOUR)
    handle.location = tracked + (0.05, 0.0, 0.0)
    bpy.context.view_layer.update()
    assert tuple(handle.color) == tracked_colour  # not keyed: the move is not used
    handle.keyframe_insert("location", frame=frame)
    bpy.context.view_layer.update()  # as Blender does after the key
    assert np.allclose(handle.color, handles.EDITED_COLOUR), tuple(handle.color)
    handle.location = tracked  # keyed back onto its track: no longer an edit
    handle.keyframe_insert("location", frame=frame)
    bpy.context.view_layer.update()
    assert tuple(handle.color) == tracked_colour, tuple(handle.color)


def test_a_count_of_one_reads_in_the_singular():
    scene, _, _ = _baked_scene()
    offset = scene.meshcap.frame_offset
    scene.frame_set(4 + offset)
    objects = handles.handle_objects()
    for obj in bpy.context.selected_objects:
        obj.select_set(False)
    objects[0].select_set(True)
    scene.meshcap_edit.frame_first = scene.meshcap_edit.frame_last = 4 + offset
    reports = _Reports()
    reports.mute, reports.use_range = True, True
    assert handles.MESHCAP_OT_mute_handles.execute(reports, bpy.context) == {"FINISHED"}
    reports.mode = "CURRENT"
    assert handles.MESHCAP_OT_resolve.execute(reports, bpy.context) == {"FINISHED"}
    infos = [text for kind, text in reports.lines if kind == {"INFO"}]
    assert infos[0] == f"MeshCap: muted 1 handle on {4 + offset}..{4 + offset}", infos
    assert infos[1].startswith("MeshCap: re-solved 1 frame in "), infos
    assert handles.text.count(len(objects), "handle") == f"{len(objects)} handles"


harness.run(dict(globals()))
