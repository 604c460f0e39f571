"""The "PC2 + Mesh Cache" bake for long sequences: the deformed frames go to a PC2 file and one
Mesh Cache modifier named MODIFIER plays it. Re-baking reuses MeshCap's modifier; the artist's
other modifiers are never touched. A bake never overwrites a file: an undo step, or another
.blend saved from this one, may still play it, and the modifier's path is all they keep."""

import os

import bpy
import numpy as np

from ..core import bake, pc2
from ..core.text import count
from . import paths

MODIFIER = "MeshCap Cache"


def default_path(obj):
    return f"//{bpy.path.clean_name(obj.name)}_meshcap.pc2"


def meshcap_modifier(obj):
    modifier = obj.modifiers.get(MODIFIER)
    return modifier if modifier is not None and modifier.type == "MESH_CACHE" else None


def resolve(path, obj):
    """The absolute file of a PC2 path setting (empty = next to the .blend). Relative paths
    need a saved .blend: the modifier keeps them relative so the .blend and its cache can move
    together."""
    path = path or default_path(obj)
    if path.startswith("//") and not bpy.data.filepath:
        raise ValueError(f"the PC2 path '{path}' is relative to the .blend: save the .blend "
                         f"first or give an absolute path")
    absolute = bpy.path.abspath(path)
    if path.endswith(("/", "\\")) or os.path.isdir(absolute):
        raise ValueError(f"the PC2 path '{path}' is a folder: give a file in it, e.g. "
                         f"'{os.path.join(path, os.path.basename(default_path(obj)))}'")
    return path, absolute


def earlier_files(absolute):
    """Earlier bakes' files beside `absolute` (the bake's own path, paths.numbered or not):
    those of the same base name that no Mesh Cache modifier of this .blend plays (another
    object's cache is not an earlier bake), `absolute` left out."""
    base = paths.unnumbered(absolute)
    played = {os.path.normcase(os.path.abspath(bpy.path.abspath(m.filepath)))
              for o in bpy.data.objects for m in o.modifiers if m.type == "MESH_CACHE"}
    found = []
    for number in range(1000):
        candidate = paths.numbered(base, number)
        if candidate != absolute and os.path.isfile(candidate) and \
                os.path.normcase(os.path.abspath(candidate)) not in played:
            found.append(candidate)
    return found


def remove(obj):
    """Removes MeshCap's Mesh Cache modifier (the file stays on disk, so undo still plays it)."""
    modifier = meshcap_modifier(obj)
    if modifier is None:
        return False
    obj.modifiers.remove(modifier)
    return True


def bake_frames(obj, capture_frames, positions_world, frame_offset, path):
    """positions_world: F x V x 3 (world metres) for `capture_frames`. Writes the PC2 file in the
    object's local coordinates and points MeshCap's Mesh Cache modifier at it, first in the
    stack so that it replaces the rest shape. The file is `path`, or when that exists the first
    free `<stem>.NNN.pc2` beside it (paths.first_free). Returns the absolute file written."""
    vertices = len(obj.data.vertices)
    positions_world = np.asarray(positions_world)
    if positions_world.ndim != 3 or positions_world.shape[1:] != (vertices, 3):
        raise ValueError(f"'{obj.name}' has {count(vertices, 'vertex', 'vertices')} but the bake "
                         f"has shape {positions_world.shape}")
    mapping = pc2.frame_mapping(capture_frames, frame_offset)
    setting, absolute = paths.first_free(*resolve(path, obj))
    matrix = np.array(obj.matrix_world)
    local = np.stack([bake.world_to_local(world, matrix) for world in positions_world])
    pc2.write(absolute, local, mapping["start_frame"], mapping["sample_rate"])

    modifier = meshcap_modifier(obj)
    if modifier is None:
        modifier = obj.modifiers.new(MODIFIER, "MESH_CACHE")
        with bpy.context.temp_override(object=obj, active_object=obj):
            bpy.ops.object.modifier_move_to_index(modifier=modifier.name, index=0)
    modifier.cache_format = "PC2"
    modifier.filepath = setting
    modifier.time_mode = "FRAME"
    modifier.play_mode = "SCENE"
    modifier.frame_start = mapping["frame_start"]
    modifier.frame_scale = mapping["frame_scale"]
    modifier.interpolation = "LINEAR"
    modifier.deform_mode = "OVERWRITE"
    modifier.factor = 1.0
    modifier.forward_axis, modifier.up_axis = "POS_Y", "POS_Z"
    modifier.flip_axis = set()
    obj.update_tag()
    return absolute


def baked_local_frames(obj):
    """The PC2 samples MeshCap's modifier plays, object-local [S, V, 3]; None without one."""
    modifier = meshcap_modifier(obj)
    if modifier is None:
        return None
    path = bpy.path.abspath(modifier.filepath)
    if not os.path.isfile(path):
        raise ValueError(f"'{obj.name}': the Mesh Cache file '{path}' is missing (bake again)")
    samples, _, _ = pc2.read(path)
    return samples
