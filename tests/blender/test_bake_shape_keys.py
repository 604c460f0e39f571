"""Baked shape keys play back the given world positions exactly, one key per frame, and a
re-bake replaces only MeshCap's keys."""

import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_addon()
from meshcap.blender import shape_keys  # noqa: E402


def _cube_with_user_key():
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0.5, -1.0, 1.0), rotation=(0.2, 0.0, 0.7))
    obj = bpy.context.active_object
    obj.shape_key_add(name="Basis")
    smile = obj.shape_key_add(name="Smile")
    smile.data[0].co.z += 0.25
    return obj


def _frames(obj, count, scale):
    rest = harness.evaluated_world(obj)
    rng = np.random.default_rng(int(scale * 100))
    return np.stack([rest + scale * rng.normal(size=rest.shape) for _ in range(count)])


def test_every_frame_plays_back_its_positions():
    obj = _cube_with_user_key()
    scene = bpy.context.scene
    frames = [0, 1, 2, 3]
    positions = _frames(obj, len(frames), 0.05)
    names = shape_keys.bake_frames(obj, frames, positions, frame_offset=1)
    assert names == ["MeshCap 0000", "MeshCap 0001", "MeshCap 0002", "MeshCap 0003"]
    for frame, expected in zip(frames, positions):
        scene.frame_set(frame + 1)
        assert np.abs(harness.evaluated_world(obj) - expected).max() < 1e-5


def test_rebake_keeps_other_keys_and_replaces_ours():
    obj = _cube_with_user_key()
    shape_keys.bake_frames(obj, [0, 1, 2], _frames(obj, 3, 0.02), frame_offset=1)
    second = _frames(obj, 2, 0.03)
    shape_keys.bake_frames(obj, [0, 1], second, frame_offset=1)
    names = [k.name for k in obj.data.shape_keys.key_blocks]
    assert names == ["Basis", "Smile", "MeshCap 0000", "MeshCap 0001"], names
    assert abs(obj.data.shape_keys.key_blocks["Smile"].data[0].co.z - (-0.5 + 0.25)) < 1e-6
    curves = obj.data.shape_keys.animation_data.action.fcurves
    assert sorted(c.data_path for c in curves) == [
        'key_blocks["MeshCap 0000"].value', 'key_blocks["MeshCap 0001"].value']
    bpy.context.scene.frame_set(2)
    assert np.abs(harness.evaluated_world(obj) - second[1]).max() < 1e-5


def test_wrong_vertex_count_is_refused():
    obj = _cube_with_user_key()
    try:
        shape_keys.bake_frames(obj, [0], np.zeros((1, 5, 3)), frame_offset=1)
    except ValueError as error:
        assert "has 8 vertices" in str(error)
    else:
        raise AssertionError("accepted a bake of the wrong size")


harness.run(dict(globals()))
