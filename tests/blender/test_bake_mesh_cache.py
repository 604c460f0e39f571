"""The PC2 + Mesh Cache bake: the evaluated mesh plays the given world positions at scene frame
offset + f, the artist's modifiers stay (and apply after MeshCap's), a re-bake replaces only
MeshCap's modifier and writes a file of its own (undo plays the earlier one), and a saved .blend
with a relative path plays the same."""

import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_addon()
from meshcap.blender import mesh_cache  # noqa: E402
from meshcap.core import pc2  # noqa: E402

WORK = tempfile.mkdtemp(prefix="meshcap_cache_")
LIFT = 0.04  # the user's Displace modifier: no texture, so every vertex moves 0.5 * LIFT in z


def _cube_with_user_modifier():
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0.5, -1.0, 1.0), rotation=(0.2, 0.0, 0.7))
    obj = bpy.context.active_object
    displace = obj.modifiers.new("Lift", "DISPLACE")
    displace.direction, displace.space, displace.strength = "Z", "LOCAL", LIFT
    return obj


def _frames(obj, count, scale, seed):
    rest = harness.evaluated_world(obj)
    rng = np.random.default_rng(seed)
    return np.stack([rest + scale * rng.normal(size=rest.shape) for _ in range(count)])


def _lifted(obj, world):
    """What the user's Displace makes of MeshCap's positions: 0.5 * LIFT along local z."""
    M = np.array(obj.matrix_world)
    return world + M[:3, :3] @ np.array([0.0, 0.0, 0.5 * LIFT])


def _worst(obj, frames, positions, offset):
    worst = 0.0
    for f, expected in zip(frames, positions):
        bpy.context.scene.frame_set(f + offset)
        worst = max(worst, float(np.abs(harness.evaluated_world(obj) - _lifted(obj, expected))
                                 .max()))
    return worst


def test_every_frame_plays_back_and_user_modifiers_stay_after_ours():
    obj = _cube_with_user_modifier()
    frames = [3, 4, 5, 6]
    positions = _frames(obj, len(frames), 0.05, 1)
    path = mesh_cache.bake_frames(obj, frames, positions, 10, os.path.join(WORK, "a.pc2"))
    assert [m.name for m in obj.modifiers] == [mesh_cache.MODIFIER, "Lift"]
    worst = _worst(obj, frames, positions, 10)
    print(f"MeshCap test: Mesh Cache playback differs by {worst:.2e} m at most")
    assert worst < 1e-5, worst
    samples, start, rate = pc2.read(path)
    assert samples.shape == (4, 8, 3) and (start, rate) == (13.0, 1.0)
    # Before the first and after the last baked frame the ends hold, as with shape keys.
    bpy.context.scene.frame_set(1)
    assert np.abs(harness.evaluated_world(obj) - _lifted(obj, positions[0])).max() < 1e-5


def test_evenly_spaced_frames_map_exactly():
    obj = _cube_with_user_modifier()
    frames = [0, 2, 4]
    positions = _frames(obj, len(frames), 0.05, 2)
    mesh_cache.bake_frames(obj, frames, positions, 1, os.path.join(WORK, "step.pc2"))
    assert _worst(obj, frames, positions, 1) < 1e-5
    bpy.context.scene.frame_set(2)  # halfway between capture frames 0 and 2
    middle = _lifted(obj, (positions[0] + positions[1]) / 2)
    assert np.abs(harness.evaluated_world(obj) - middle).max() < 1e-5


def test_rebake_replaces_our_modifier_and_file_only():
    obj = _cube_with_user_modifier()
    smooth = obj.modifiers.new("Artist Smooth", "SMOOTH")
    smooth.factor = 0.0
    path = os.path.join(WORK, "rebake.pc2")
    mesh_cache.bake_frames(obj, [0, 1, 2], _frames(obj, 3, 0.02, 3), 1, path)
    with bpy.context.temp_override(object=obj):  # the artist reorders: ours after Lift
        bpy.ops.object.modifier_move_to_index(modifier=mesh_cache.MODIFIER, index=1)
    second = _frames(obj, 2, 0.03, 4)
    again = mesh_cache.bake_frames(obj, [0, 1], second, 1, path)
    assert [m.name for m in obj.modifiers] == ["Lift", mesh_cache.MODIFIER, "Artist Smooth"]
    assert again == os.path.join(WORK, "rebake.001.pc2"), again
    assert pc2.read(again)[0].shape == (2, 8, 3)
    assert pc2.read(path)[0].shape == (3, 8, 3)  # the first bake's file, as it was
    assert mesh_cache.earlier_files(again) == [path]
    assert mesh_cache.earlier_files(path) == []  # `again` is what the modifier plays
    # Another object's cache of the same name is no earlier bake of this one.
    other = bpy.data.objects.new("other", obj.data.copy())
    bpy.context.scene.collection.objects.link(other)
    mesh_cache.bake_frames(other, [0, 1], second, 1, path)
    assert mesh_cache.earlier_files(again) == [path]
    bpy.data.objects.remove(other)
    # A folder as the PC2 path is refused, naming a file in it.
    try:
        mesh_cache.bake_frames(obj, [0, 1], second, 1, WORK + os.sep)
    except ValueError as error:
        assert "is a folder: give a file in it, e.g. '" in str(error), error
    else:
        raise AssertionError("baked into a folder's hidden file")
    assert not [n for n in os.listdir(WORK) if n.startswith(".meshcap_")]  # no temporaries
    assert mesh_cache.remove(obj) and [m.name for m in obj.modifiers] == ["Lift", "Artist Smooth"]
    assert not mesh_cache.remove(obj)


def test_undo_of_a_rebake_plays_the_earlier_bake():
    """The modifier's path is all an undo step keeps: each bake's file stays as it was."""
    obj = _cube_with_user_modifier()
    name = obj.name
    path = os.path.join(WORK, "undo.pc2")
    first, second = _frames(obj, 2, 0.02, 8), _frames(obj, 2, 0.03, 9)
    assert mesh_cache.bake_frames(obj, [0, 1], first, 1, path) == path
    bpy.ops.ed.undo_push(message="first bake")
    assert mesh_cache.bake_frames(obj, [0, 1], second, 1, path) != path
    bpy.ops.ed.undo_push(message="second bake")
    assert _worst(obj, [0, 1], second, 1) < 1e-5
    bpy.ops.ed.undo()
    obj = bpy.data.objects[name]
    assert _worst(obj, [0, 1], first, 1) < 1e-5
    bpy.ops.ed.redo()
    assert _worst(bpy.data.objects[name], [0, 1], second, 1) < 1e-5


def test_relative_path_saves_reopens_and_moves_with_the_blend():
    obj = _cube_with_user_modifier()
    folder = os.path.join(WORK, "project")
    os.makedirs(folder)
    try:
        mesh_cache.bake_frames(obj, [0, 1], _frames(obj, 2, 0.02, 5), 1, "//cache/a.pc2")
    except ValueError as error:
        assert "save the .blend first" in str(error), error
    else:
        raise AssertionError("baked a relative path next to an unsaved .blend")
    blend = os.path.join(folder, "shot.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    obj = bpy.data.objects[obj.name]
    frames = [0, 1, 2]
    positions = _frames(obj, 3, 0.05, 6)
    path = mesh_cache.bake_frames(obj, frames, positions, 1, "")
    assert path == os.path.join(folder, f"{obj.name}_meshcap.pc2"), path
    assert obj.modifiers[mesh_cache.MODIFIER].filepath.startswith("//")
    name = obj.name
    bpy.ops.wm.save_mainfile()
    moved = os.path.join(WORK, "moved")
    shutil.copytree(folder, moved)
    bpy.ops.wm.open_mainfile(filepath=os.path.join(moved, "shot.blend"))
    obj = bpy.data.objects[name]
    assert bpy.path.abspath(obj.modifiers[mesh_cache.MODIFIER].filepath).startswith(moved)
    assert _worst(obj, frames, positions, 1) < 1e-5


def test_wrong_vertex_count_is_refused():
    obj = _cube_with_user_modifier()
    try:
        mesh_cache.bake_frames(obj, [0], np.zeros((1, 5, 3)), 1, os.path.join(WORK, "x.pc2"))
    except ValueError as error:
        assert "has 8 vertices" in str(error)
    else:
        raise AssertionError("accepted a bake of the wrong size")
    assert mesh_cache.meshcap_modifier(obj) is None


def test_bake_operator_reports_an_unsaved_relative_path():
    obj = _cube_with_user_modifier()
    from meshcap.blender import track_store

    rest = harness.evaluated_world(obj)
    positions = np.stack([rest, rest + [0.0, 0.0, 0.01]]).astype(np.float32)
    track_store.store(bpy.context.scene, {
        "positions": positions, "confidence": np.full((2, 8), 500.0, np.float32),
        "frames": np.array([0, 1], np.int32), "selected": np.zeros(8, bool)})
    settings = bpy.context.scene.meshcap
    settings.scan, settings.bake_mode = obj, "MESH_CACHE"
    error = harness.error_of(bpy.ops.meshcap.bake)
    assert "save the .blend first" in error and obj.name in error, error
    assert mesh_cache.meshcap_modifier(obj) is None


harness.run(dict(globals()))
