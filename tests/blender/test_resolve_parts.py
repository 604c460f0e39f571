"""Re-solving a scan of loose parts: the bake poses a part that no constraint holds in the
silhouettes (the part fit), and so does Re-solve, from the frame before, so an unedited frame
re-solves as it was baked, alone or with the rest (with the contour fit off: both fits are
discrete searches, so on a kit of parts with the contour fit on a re-solve ends up to centimetres
from the bake); a bake from before the re-solve did this, or
without the capture folder, re-solves the part hanging from its neighbour as it used to.

The scan is the sample's with the faces around its right lower leg removed, so the shin and foot
are a part of their own, and the tracks (synthetic, on the ground-truth surface) are on the rest
of the body only."""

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
from meshcap.core import bake  # noqa: E402

FRAMES = 8
GROUND_TRUTH = sample_tracks.ground_truth(harness.SAMPLE, FRAMES)


def _leg(V):
    return (V[:, 2] < 0.45) & (V[:, 0] > 0.01)  # [m] the lower leg on +x


def _cut_leg(scan):
    """Removes the faces that join the lower leg to the body; the vertices stay, in order."""
    mesh = scan.data
    V = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
    mesh.vertices.foreach_get("co", V)
    V = V.reshape(-1, 3)
    leg = _leg(V)
    faces = [list(p.vertices) for p in mesh.polygons]
    kept = [f for f in faces if len(set(leg[f])) == 1]
    mesh.clear_geometry()
    mesh.from_pydata(V.tolist(), [], kept)
    mesh.update()
    return leg, len(faces) - len(kept)


def _baked_scene():
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    settings = scene.meshcap
    settings.capture_dir = harness.SAMPLE
    settings.contour = False  # the solves are compared exactly
    assert bpy.ops.meshcap.import_scan(
        filepath=os.path.join(harness.SAMPLE, "scan.obj")) == {"FINISHED"}
    scan = bpy.context.active_object
    leg, removed = _cut_leg(scan)
    V, F = (np.asarray(a) for a in handles.pipeline_ops.scan_arrays(scan))
    assert removed > 0 and _core.scan_parts(V, F) == 2, (removed, _core.scan_parts(V, F))
    tracks, ids = sample_tracks.make_tracks(GROUND_TRUTH)
    body = ~leg[ids]
    tracks = {"positions": tracks["positions"][:, body], "confidence": tracks["confidence"][:, body],
              "frames": tracks["frames"], "selected": tracks["selected"][body]}
    settings.t_dist = 0.12
    track_store.store(scene, tracks)
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    assert bpy.ops.meshcap.create_handles() == {"FINISHED"}
    handles.clear_cache()
    return scene, scan, leg


def _frames(scan):
    """The baked frames in world coordinates, #frames x #V x 3."""
    frames = track_store.tracks_object()["meshcap_frames"]
    return np.asarray(handles.pipeline_ops.baked_world_frames(scan, frames), dtype=np.float64)


def _leg_error(frames, leg):
    """[m] the mean distance of the leg's vertices from the truth, per frame."""
    return np.linalg.norm(frames[:, leg] - GROUND_TRUTH[:, leg], axis=2).mean(axis=1)


def test_resolving_reproduces_the_bakes_fitted_loose_leg():
    scene, scan, leg = _baked_scene()
    baked = _frames(scan)
    assert track_store.tracks_object()["meshcap_part_fit_applied"]
    assert bpy.ops.meshcap.resolve(mode="ALL") == {"FINISHED"}
    again = _frames(scan)
    worst = float(np.abs(again - baked).max())
    # Frame 5 alone: its part fit starts from the baked frame 4.
    scene.frame_set(scene.meshcap.frame_offset + 5)
    assert bpy.ops.meshcap.resolve(mode="CURRENT") == {"FINISHED"}
    alone = float(np.abs(_frames(scan)[5] - baked[5]).max())

    # As a bake from before the re-solve fitted parts: the leg hangs from the knee instead.
    track_store.tracks_object()["meshcap_part_fit_applied"] = False
    assert bpy.ops.meshcap.resolve(mode="ALL") == {"FINISHED"}
    hanging = _frames(scan)
    fitted_error, hanging_error = _leg_error(baked, leg), _leg_error(hanging, leg)
    print(f"MeshCap test: re-solve of a fitted loose leg vs the bake: {worst:.2e} m (frame 5 "
          f"alone {alone:.2e} m); leg error fitted {1000 * fitted_error.mean():.1f} mm, "
          f"hanging {1000 * hanging_error.mean():.1f} mm")
    assert worst < 1e-4 and alone < 1e-4, (worst, alone)
    # What the frame before gives: from the solve's pose alone the leg ends elsewhere.
    track_store.tracks_object()["meshcap_part_fit_applied"] = True
    V, F = (np.asarray(a) for a in handles.pipeline_ops.scan_arrays(scan))
    fits = handles.baked_fits(scene.meshcap, V, F)[0]
    held = [int(v) for v in track_store.tracks_object()["meshcap_targets"]]
    continued = fits.parts(V, F, held, hanging[5], 5, previous=baked[4])
    first = fits.parts(V, F, held, hanging[5], 5)
    assert float(np.abs(continued - baked[5]).max()) < 1e-4
    assert float(np.abs(first - baked[5]).max()) > 1e-3
    # The body (held by its tracks) is the same either way; the leg is not.
    assert float(np.abs(hanging[:, ~leg] - baked[:, ~leg]).max()) < 1e-4
    assert hanging_error.mean() > 2 * fitted_error.mean(), (hanging_error, fitted_error)


def test_without_the_capture_the_leg_hangs_with_a_warning():
    scene, scan, leg = _baked_scene()
    baked = _frames(scan)
    scene.meshcap.capture_dir = os.path.join(tempfile.mkdtemp(prefix="meshcap_parts_"), "gone")
    reports = []
    rows = list(range(FRAMES))
    solved = handles.solve_rows(scene, rows, report=lambda kind, text: reports.append((kind, text)))
    warnings = [text for kind, text in reports if kind == {"WARNING"}]
    assert len(warnings) == 1 and "re-solved without the part fit" in warnings[0], reports
    moved = max(float(np.abs(solved[r][leg] - baked[r][leg]).max()) for r in rows)
    body = max(float(np.abs(solved[r][~leg] - baked[r][~leg]).max()) for r in rows)
    assert moved > 0.05 and body < 1e-4, (moved, body)
    # A handle on the leg: every part holds one, there is nothing to part-fit, so no warning.
    scene.frame_set(scene.meshcap.frame_offset + 2)
    assert bpy.ops.meshcap.add_handle(vertex=int(np.flatnonzero(leg)[0])) == {"FINISHED"}
    reports.clear()
    handles.solve_rows(scene, rows, report=lambda kind, text: reports.append((kind, text)))
    assert not [text for kind, text in reports if kind == {"WARNING"}], reports


harness.run(globals())
