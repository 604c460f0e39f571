"""Baking deformed frames into shape keys on the scan object, and removing only MeshCap's own
keys on a re-bake (the artist's other shape keys are never touched)."""

import numpy as np

from ..core import bake
from ..core.text import count as counted


def remove_meshcap_keys(obj):
    keys = obj.data.shape_keys
    if keys is None:
        return 0
    action = keys.animation_data.action if keys.animation_data else None
    removed = 0
    for block in list(keys.key_blocks):
        if bake.is_meshcap_key(block.name):
            if action is not None:
                path = f'key_blocks["{block.name}"].value'
                for curve in [c for c in action.fcurves if c.data_path == path]:
                    action.fcurves.remove(curve)
            obj.shape_key_remove(block)
            removed += 1
    return removed


def bake_frames(obj, capture_frames, positions_world, frame_offset):
    """positions_world: F x V x 3 (world metres, scan vertex order) for `capture_frames` (F).
    Replaces MeshCap's keys; returns the names of the keys written."""
    mesh = obj.data
    count = len(mesh.vertices)
    positions_world = np.asarray(positions_world)
    if positions_world.ndim != 3 or positions_world.shape[1:] != (count, 3):
        raise ValueError(f"'{obj.name}' has {counted(count, 'vertex', 'vertices')} but the "
                         f"bake has shape {positions_world.shape}")
    remove_meshcap_keys(obj)
    if mesh.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)
    matrix = np.array(obj.matrix_world)
    names = []
    for frame, world in zip(capture_frames, positions_world):
        block = obj.shape_key_add(name=bake.key_name(int(frame)), from_mix=False)
        block.data.foreach_set("co", bake.world_to_local(world, matrix).ravel())
        names.append(block.name)
    _keyframe(mesh.shape_keys, bake.keyframes(capture_frames, frame_offset))
    mesh.update()
    return names


def _keyframe(keys, plan):
    if keys.animation_data is None:
        keys.animation_data_create()
    if keys.animation_data.action is None:
        import bpy

        keys.animation_data.action = bpy.data.actions.new(f"{keys.user.name} MeshCap")
    action = keys.animation_data.action
    for frame, points in plan.items():
        name = bake.key_name(frame)
        keys.key_blocks[name].value = 0.0
        curve = action.fcurves.new(f'key_blocks["{name}"].value')
        curve.keyframe_points.add(len(points))
        curve.keyframe_points.foreach_set("co", [c for point in points for c in point])
        for point in curve.keyframe_points:
            point.interpolation = "LINEAR"
        curve.update()
