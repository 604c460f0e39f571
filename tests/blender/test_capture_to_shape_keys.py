"""Import, capture, track, align and bake in a real Blender: one MeshCap shape key per frame,
the evaluated mesh equals the CLI's anim.pc2 on the same input, re-baking keeps other keys, the
PC2 + Mesh Cache bake plays the same motion, bad input is reported."""

import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_addon()
from meshcap.blender import mesh_cache, pipeline_ops  # noqa: E402
from meshcap.core import pc2  # noqa: E402

FRAMES = (0, 8)
SAME_AS_CLI = 1e-4  # [m] a bake equals the CLI run (see the first test)
# [m] mean vertex difference with the contour fit on: its rim and pixel decisions are discrete,
# so the float32 rounding can move a few rim vertices by a millimetre (max measured 1.2e-3 m)
CONTOUR_AS_CLI = 2e-4
WORK = tempfile.mkdtemp(prefix="meshcap_e2e_")
CACHE = os.path.join(WORK, "cache")
CLI_OUT = os.path.join(WORK, "cli")


def _fresh_scene():
    bpy.ops.wm.read_homefile(use_empty=True)
    settings = bpy.context.scene.meshcap
    settings.capture_dir = harness.SAMPLE
    settings.use_frame_range = True
    settings.frame_begin, settings.frame_end = FRAMES
    settings.cache_dir = CACHE
    return settings


def _cli_run(out, *options):
    subprocess.run([os.environ["MESHCAP_CLI"], "run", harness.SAMPLE, "-o", out, "--frames",
                    f"{FRAMES[0]}:{FRAMES[1]}", "--cache", CACHE, "-q", *options], check=True)
    return pc2.read(os.path.join(out, "anim.pc2"))[0]


def test_bake_matches_the_cli_and_rebake_keeps_other_keys():
    # The exact comparison without the contour fit (its discrete decisions, see CONTOUR_AS_CLI);
    # with it, at the end.
    expected = _cli_run(CLI_OUT, "--contour", "0")

    settings = _fresh_scene()
    settings.contour = False
    assert bpy.ops.meshcap.import_capture(directory=harness.SAMPLE) == {"FINISHED"}
    assert bpy.ops.meshcap.import_scan(filepath=os.path.join(harness.SAMPLE, "scan.obj")) == {
        "FINISHED"}
    assert bpy.ops.meshcap.track() == {"FINISHED"}
    assert settings.trajectories > 0
    assert bpy.ops.meshcap.align_scan() == {"FINISHED"}
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    scan = settings.scan
    keys = [k.name for k in scan.data.shape_keys.key_blocks]
    assert keys == ["Basis"] + [f"MeshCap {f:04d}" for f in range(*FRAMES)], keys
    assert len(expected) == FRAMES[1] - FRAMES[0]
    worst, from_keys = _played(scan, expected)
    print(f"MeshCap test: largest difference to the CLI's anim.pc2 {worst:.2e} m")
    # Blender holds the aligned scan as float32 local coordinates times a float32 matrix, the CLI
    # in double; the late tracks' contour-fitted first pass carries that rounding (~1e-7 m) to
    # ~1e-5 m. SAME_AS_CLI is far below anything visible and far above a different solve.
    assert worst < SAME_AS_CLI, worst

    smile = scan.shape_key_add(name="Smile", from_mix=False)
    smile.data[0].co.z += 0.01
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    keys = [k.name for k in scan.data.shape_keys.key_blocks]
    assert "Smile" in keys and sum(k.startswith("MeshCap ") for k in keys) == len(expected), keys

    assert bpy.ops.meshcap.evaluate() == {"FINISHED"}
    # Evaluate measures the bake as the CLI's run measured the same animation...
    evaluated = json.loads(settings.metrics_json)["summary"]["overlap"]
    with open(os.path.join(CLI_OUT, "metrics.json")) as f:
        cli_overlap = json.load(f)["summary"]["overlap"]
    assert abs(evaluated - cli_overlap) < 1e-3, (evaluated, cli_overlap)
    # ... against the silhouettes of the bake's Recover Soles, whatever the panel says since.
    stored = pipeline_ops.track_store.tracks_object()
    assert abs(stored["meshcap_recover_depth"] - 0.04) < 1e-6  # the panel's, float32
    depth = stored["meshcap_recover_depth"]
    stored["meshcap_recover_depth"] = 0.0  # as a bake with Recover Soles off stores it
    assert bpy.ops.meshcap.evaluate() == {"FINISHED"}
    colour_only = json.loads(settings.metrics_json)["summary"]["overlap"]
    frames = pipeline_ops.track_store.load()["frames"]
    V, F = pipeline_ops.scan_arrays(scan)
    direct = pipeline_ops._native().measure_frames(
        harness.SAMPLE, V, F, pipeline_ops.baked_world_frames(scan, frames), frames,
        recover_depth=0.0)
    assert abs(colour_only - np.mean([m["overlap"] for m in direct])) < 1e-9
    assert abs(colour_only - evaluated) > 1e-4, (colour_only, evaluated)
    stored["meshcap_recover_depth"] = depth
    assert bpy.ops.meshcap.evaluate() == {"FINISHED"}
    assert json.loads(settings.metrics_json)["summary"]["overlap"] == evaluated

    # Open Report writes the bake as a run folder and its report.html (the browser is not
    # opened here): the panel's numbers, the sample's ground truth, pictures of the bake.
    assert bpy.ops.meshcap.report(open_browser=False) == {"FINISHED"}
    from meshcap.blender import report_ops
    with open(os.path.join(report_ops.report_dir(bpy.context), "report.html")) as f:
        page = f.read()
    overlap = json.loads(settings.metrics_json)["summary"]["overlap"]
    assert f"<td>{100 * overlap:.1f}%</td>" in page, page[:3000]
    assert "vertex error p95" in page
    assert page.count("data:image/jpeg;base64,") == 18

    # Saved and reopened, everything is still there.
    path = os.path.join(WORK, "saved.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    settings = bpy.context.scene.meshcap
    assert settings.trajectories > 0 and settings.baked_frames == len(expected)
    assert settings.scan is not None and len(settings.scan.data.shape_keys.key_blocks) == len(keys)
    assert pipeline_ops.track_store.load()["positions"].shape[0] == len(expected)

    # PC2 + Mesh Cache: the same motion at every frame, MeshCap's keys gone, the artist's key and
    # modifier kept; the file lands next to the .blend.
    scan = settings.scan
    user = scan.modifiers.new("Artist Displace", "DISPLACE")
    user.strength = 0.0
    settings.bake_mode, settings.pc2_path = "MESH_CACHE", "//anim_meshcap.pc2"
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    assert [k.name for k in scan.data.shape_keys.key_blocks] == ["Basis", "Smile"]
    assert [m.name for m in scan.modifiers] == [mesh_cache.MODIFIER, "Artist Displace"]
    assert os.path.isfile(os.path.join(WORK, "anim_meshcap.pc2"))
    worst, from_cache = _played(scan, expected)
    print(f"MeshCap test: Mesh Cache bake vs anim.pc2 {worst:.2e} m, vs the shape keys "
          f"{np.abs(from_cache - from_keys).max():.2e} m")
    assert worst < SAME_AS_CLI and np.abs(from_cache - from_keys).max() < 1e-5, worst
    assert settings.metrics_json == ""  # the bake cleared the previous bake's measures
    assert bpy.ops.meshcap.evaluate() == {"FINISHED"}
    assert bpy.ops.meshcap.report(open_browser=False) == {"FINISHED"}  # a PC2 bake is a bake
    bpy.ops.wm.save_mainfile()
    bpy.ops.wm.open_mainfile(filepath=path)
    settings = bpy.context.scene.meshcap
    worst, _ = _played(settings.scan, expected)
    assert worst < SAME_AS_CLI, worst

    # And back: shape keys again, MeshCap's modifier removed, the artist's stays.
    settings.bake_mode = "SHAPE_KEYS"
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    scan = settings.scan
    assert [m.name for m in scan.modifiers] == ["Artist Displace"]
    assert len(scan.data.shape_keys.key_blocks) == len(keys)
    assert _played(scan, expected)[0] < SAME_AS_CLI

    # The default bake, with the contour fit, against the CLI's default run.
    with_contour = _cli_run(os.path.join(WORK, "cli_contour"))
    assert np.abs(with_contour - expected).max() > 1e-3  # the fit did something
    settings.contour = True
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    _, played = _played(settings.scan, with_contour)
    mean = float(np.linalg.norm(played - with_contour, axis=2).mean())
    print(f"MeshCap test: contour-fitted bake vs the CLI's: mean {mean:.2e} m, "
          f"max {np.abs(played - with_contour).max():.2e} m")
    assert mean < CONTOUR_AS_CLI, mean

    # Track again after Create Handles (here from the cache, with a stricter T_CONF): the old
    # handles pointed into the previous trajectories, so they go, with a warning.
    from meshcap.blender import handles
    assert bpy.ops.meshcap.create_handles() == {"FINISHED"}
    assert handles.handle_objects()
    settings.t_conf = 2 * settings.t_conf
    assert bpy.ops.meshcap.track() == {"FINISHED"}
    assert handles.handle_objects() == []
    bpy.context.scene.frame_set(FRAMES[0] + settings.frame_offset + 1)  # no stale display


def _played(scan, expected):
    """(largest difference to `expected` over the frames, the evaluated world frames)."""
    offset = bpy.context.scene.meshcap.frame_offset
    played = []
    for frame in range(*FRAMES):
        bpy.context.scene.frame_set(frame + offset)
        played.append(harness.evaluated_world(scan))
    played = np.stack(played)
    return float(np.abs(played - expected).max()), played


def test_bake_before_tracking_is_reported():
    _fresh_scene()
    bpy.ops.mesh.primitive_cube_add()
    error = harness.error_of(bpy.ops.meshcap.bake)
    assert "run Track first" in error, error


def test_a_scan_not_on_the_subject_is_refused_by_bake():
    """A scan in millimetres (Align refuses it; Bake used to bake 1 constraint on it)."""
    import sample_tracks
    from meshcap.blender import track_store
    settings = _fresh_scene()
    assert bpy.ops.meshcap.import_scan(
        filepath=os.path.join(harness.SAMPLE, "scan.obj")) == {"FINISHED"}
    tracks, _ = sample_tracks.make_tracks(sample_tracks.ground_truth(harness.SAMPLE, 4))
    track_store.store(bpy.context.scene, tracks)
    settings.contour = False
    settings.scan.scale = (1000, 1000, 1000)
    error = harness.error_of(bpy.ops.meshcap.bake)
    assert "deformation: the scan is not on the subject: the trajectories at frame 0 lie a " \
        "median " in error, error
    assert "it is probably in millimetres: scale it by 0.001" in error, error
    assert settings.scan.data.shape_keys is None, "keys written"


def test_scan_without_faces_is_reported():
    settings = _fresh_scene()
    mesh = bpy.data.meshes.new("points")
    mesh.vertices.add(3)
    obj = bpy.data.objects.new("points", mesh)
    bpy.context.scene.collection.objects.link(obj)
    settings.scan = obj
    error = harness.error_of(bpy.ops.meshcap.align_scan)
    assert "mesh object with faces" in error, error


harness.run(dict(globals()))
