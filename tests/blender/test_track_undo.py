"""Track is one undo step: after a finished Track, one Ctrl+Z gives back the tracks, the
handles and their edits as they were just before it (no handle left outside every collection),
and redo gives the Track's results back."""

import os
import sys
import tempfile
import types

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402
import sample_tracks  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_addon()
from meshcap.blender import handles, track_store  # noqa: E402

CACHE = tempfile.mkdtemp(prefix="meshcap_track_undo_")


def _handle_objects_in_data():
    return [o for o in bpy.data.objects if "meshcap_vertex" in o]


def _edited_scene():
    """Synthetic tracks baked with handles, one handle moved and keyed at a frame (pushed as
    its own step, as Blender does for a move in the viewport)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    settings = scene.meshcap
    settings.capture_dir = harness.SAMPLE
    settings.contour = False
    assert bpy.ops.meshcap.import_scan(
        filepath=os.path.join(harness.SAMPLE, "scan.obj")) == {"FINISHED"}
    tracks, _ = sample_tracks.make_tracks(sample_tracks.ground_truth(harness.SAMPLE, 6))
    track_store.store(scene, tracks)
    settings.trajectories = tracks["positions"].shape[1]
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    assert bpy.ops.meshcap.create_handles("EXEC_DEFAULT", True) == {"FINISHED"}
    handle = handles.handle_objects()[2]
    frame = 3 + settings.frame_offset
    scene.frame_set(frame)
    handle.location.x += 0.05
    handle.keyframe_insert("location", frame=frame)
    bpy.ops.ed.undo_push(message="move handle")
    return scene, tracks, handle.name, frame, float(handle.location.x)


def test_one_undo_after_track_restores_the_handles_and_their_edits():
    scene, tracks, name, frame, x = _edited_scene()
    count = len(handles.handle_objects())
    assert count > 0
    settings = scene.meshcap
    settings.cache_dir = CACHE
    settings.use_frame_range = True
    settings.frame_begin, settings.frame_end = 0, 3
    # undo=True: the call pushes the operator's undo step as a click on Track does.
    assert bpy.ops.meshcap.track("EXEC_DEFAULT", True) == {"FINISHED"}
    assert not handles.handle_objects()
    tracked = track_store.load()["positions"].shape
    assert tracked[0] == 3 and settings.trajectories == tracked[1], tracked

    bpy.ops.ed.undo()
    scene = bpy.context.scene
    assert len(handles.handle_objects()) == count
    assert all(o.users_collection for o in _handle_objects_in_data()), "orphaned handles"
    assert len(_handle_objects_in_data()) == count
    handle = bpy.data.objects[name]
    curve = next(c for c in handle.animation_data.action.fcurves
                 if c.data_path == "location" and c.array_index == 0)
    assert abs(curve.evaluate(frame) - x) < 1e-6, "the edit made before Track was undone too"
    restored = track_store.load()
    assert np.array_equal(restored["positions"], tracks["positions"])
    assert scene.meshcap.trajectories == tracks["positions"].shape[1]
    assert not scene.meshcap.running

    bpy.ops.ed.redo()
    assert not handles.handle_objects()
    assert track_store.load()["positions"].shape == tracked


def test_a_track_without_its_undo_step_still_applies_its_results():
    """The push before the results can fail (its poll: RuntimeError) and is skipped outside
    Object Mode (there it would be an edit-mesh step): either way the Track's results land."""
    scene, _, _, _, _ = _edited_scene()
    settings = scene.meshcap
    settings.cache_dir = CACHE
    settings.use_frame_range = True
    settings.frame_begin, settings.frame_end = 0, 3
    pushes = []

    def refused_push(message=""):
        pushes.append((bpy.context.mode, message))
        raise RuntimeError("Operator bpy.ops.ed.undo_push.poll() failed, context is incorrect")

    bpy.ops.ed = types.SimpleNamespace(undo_push=refused_push)  # bpy.ops.ed is made per lookup
    try:
        assert bpy.ops.meshcap.track("EXEC_DEFAULT", True) == {"FINISHED"}
        assert pushes == [("OBJECT", "Before Track")], pushes
        assert not handles.handle_objects()
        tracked = track_store.load()["positions"].shape
        assert tracked[0] == 3 and settings.trajectories == tracked[1], tracked

        pushes.clear()
        settings.frame_end = 2
        bpy.context.view_layer.objects.active = settings.scan
        assert bpy.ops.object.mode_set(mode="EDIT") == {"FINISHED"}
        assert bpy.ops.meshcap.track("EXEC_DEFAULT", True) == {"FINISHED"}
        assert not pushes, pushes
        assert track_store.load()["positions"].shape[0] == 2
    finally:
        del bpy.ops.ed
        if bpy.context.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")


harness.run(globals())
