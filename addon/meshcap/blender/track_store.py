"""The tracks in the .blend: one object "MeshCap Tracks" whose vertices are the trajectories,
animated by one shape key per frame (unknown positions hold the nearest known one), with the
confidences, frames and the constraint selection as custom properties. A geometry-nodes
modifier draws each vertex as a small sphere coloured by confidence, constraints larger."""

import bpy
import numpy as np
from bpy.app.handlers import persistent

from ..core import tracks as track_core
from . import shape_keys

OBJECT_NAME = "MeshCap Tracks"
COLOUR = "meshcap_colour"
BIN = "meshcap_bin"
# The Frame Offset the tracks' shape keys are keyed at (the bake's own is meshcap_frame_offset).
KEYED_OFFSET = "meshcap_keyed_offset"
# Steps of the confidence ramp the Solid view can show: it draws one material's viewport
# colour per face and ignores attributes, so each step (and the unknown grey) is a material.
BINS = 12


def tracks_object():
    obj = bpy.data.objects.get(OBJECT_NAME)
    return obj if obj is not None and obj.type == "MESH" else None


def store(scene, tracks):
    """Replaces the stored tracks with a dict of positions, confidence, frames, selected."""
    track_core.validate(tracks)
    old = tracks_object()
    if old is not None:
        mesh = old.data
        groups = [m.node_group for m in old.modifiers if m.type == "NODES" and m.node_group]
        bpy.data.objects.remove(old)
        if mesh.users == 0:
            bpy.data.meshes.remove(mesh)
        # Its point display too: one group per Track would pile up until the file is reloaded.
        for group in groups:
            if group.users == 0:
                bpy.data.node_groups.remove(group)
    held, known = track_core.held_positions(tracks["positions"])
    F, N = known.shape
    mesh = bpy.data.meshes.new(OBJECT_NAME)
    mesh.vertices.add(N)
    mesh.vertices.foreach_set("co", held[0].ravel())
    mesh.attributes.new(COLOUR, "FLOAT_COLOR", "POINT")
    mesh.attributes.new(BIN, "INT", "POINT")
    mesh.attributes.new("selected", "FLOAT", "POINT")
    mesh.attributes["selected"].data.foreach_set(
        "value", np.asarray(tracks["selected"], dtype=np.float32))
    obj = bpy.data.objects.new(OBJECT_NAME, mesh)
    scene.collection.objects.link(obj)
    obj.hide_render = True  # a viewport aid, as the handles: not in a render of the performance
    obj["meshcap_confidence"] = np.asarray(tracks["confidence"], np.float32).ravel().tolist()
    obj["meshcap_frames"] = [int(f) for f in tracks["frames"]]
    obj["meshcap_selected"] = [int(s) for s in tracks["selected"]]
    shape_keys.bake_frames(obj, tracks["frames"], held, scene.meshcap.frame_offset)
    obj[KEYED_OFFSET] = int(scene.meshcap.frame_offset)
    _add_point_display(obj)
    update_colours(scene)
    return obj


def shift_keys(action, delta):
    """Every key of `action` `delta` frames later (earlier when negative), handles too."""
    if not delta or action is None:
        return
    for curve in action.fcurves:
        for point in curve.keyframe_points:
            point.co.x += delta
            point.handle_left.x += delta
            point.handle_right.x += delta
        curve.update()


def follow_frame_offset(scene, previous):
    """After Frame Offset changed: the tracks' keys move with it, so capture frame i still plays
    at offset + i with the camera backgrounds. `previous`: the offset before, for tracks stored
    before KEYED_OFFSET was recorded."""
    obj = tracks_object()
    keys = obj.data.shape_keys if obj is not None else None
    if keys is None or keys.animation_data is None or keys.animation_data.action is None:
        return
    offset = int(scene.meshcap.frame_offset)
    delta = offset - int(obj.get(KEYED_OFFSET, previous))
    shift_keys(keys.animation_data.action, delta)
    obj[KEYED_OFFSET] = offset
    update_colours(scene)


def load(obj=None):
    """The stored tracks as a dict (NaN / 0 where unknown), or None."""
    obj = obj or tracks_object()
    if obj is None or "meshcap_frames" not in obj:
        return None
    frames = np.asarray(obj["meshcap_frames"], dtype=np.int32)
    N = len(obj.data.vertices)
    confidence = np.asarray(obj["meshcap_confidence"], dtype=np.float32).reshape(len(frames), N)
    positions = np.empty((len(frames), N, 3), dtype=np.float32)
    keys = obj.data.shape_keys.key_blocks
    buffer = np.empty(N * 3, dtype=np.float32)
    for row, frame in enumerate(frames):
        keys[shape_keys.bake.key_name(int(frame))].data.foreach_get("co", buffer)
        positions[row] = buffer.reshape(N, 3)
    positions[confidence <= 0] = np.nan
    return {"positions": positions, "confidence": confidence, "frames": frames,
            "selected": np.asarray(obj["meshcap_selected"], dtype=bool)}


def update_colours(scene):
    obj = tracks_object()
    if obj is None or "meshcap_frames" not in obj:
        return
    frames = list(obj["meshcap_frames"])
    capture_frame = scene.frame_current - scene.meshcap.frame_offset
    if not frames:
        return
    row = min(range(len(frames)), key=lambda i: abs(frames[i] - capture_frame))
    N = len(obj.data.vertices)
    confidence = np.asarray(obj["meshcap_confidence"][row * N:(row + 1) * N], dtype=np.float64)
    known, t_conf = confidence > 0, scene.meshcap.t_conf
    rgba = track_core.confidence_colours(confidence, known, t_conf)
    attributes = obj.data.attributes
    attributes[COLOUR].data.foreach_set("color", rgba.ravel())
    if BIN not in attributes:  # tracks stored before the display had bins
        attributes.new(BIN, "INT", "POINT")
    attributes[BIN].data.foreach_set(
        "value", track_core.confidence_bins(confidence, known, t_conf, BINS))
    obj.data.update()


@persistent
def on_frame_change(scene, *args):
    update_colours(scene)


def _add_point_display(obj):
    """Spheres, not a point cloud: Blender 3.4 draws a point cloud in one material (it has no
    per-point material index), so each point's bin picks one of BINS + 1 instanced spheres,
    each with its bin's material. Left as instances: realising them cost ~10 ms per 1000
    tracks on every frame change."""
    tree = bpy.data.node_groups.new(f"{OBJECT_NAME} Points", "GeometryNodeTree")
    tree.inputs.new("NodeSocketGeometry", "Geometry")
    tree.outputs.new("NodeSocketGeometry", "Geometry")
    nodes, links = tree.nodes, tree.links
    group_in, group_out = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    sphere = nodes.new("GeometryNodeMeshIcoSphere")
    sphere.inputs["Radius"].default_value = 1.0
    sphere.inputs["Subdivisions"].default_value = 1
    palette = nodes.new("GeometryNodeGeometryToInstance")
    # The multi-input lists its newest link first: linked last to first, instance i is bin i.
    for i, rgba in reversed(list(enumerate(track_core.bin_colours(BINS)))):
        name = f"MeshCap Confidence {i + 1:02d}" if i < BINS else "MeshCap Unknown"
        material = nodes.new("GeometryNodeSetMaterial")
        material.inputs["Material"].default_value = _bin_material(name, rgba)
        links.new(sphere.outputs["Mesh"], material.inputs["Geometry"])
        links.new(material.outputs["Geometry"], palette.inputs["Geometry"])
    bin_index = nodes.new("GeometryNodeInputNamedAttribute")
    bin_index.data_type = "INT"
    bin_index.inputs["Name"].default_value = BIN
    selected = nodes.new("GeometryNodeInputNamedAttribute")
    selected.data_type = "FLOAT"
    selected.inputs["Name"].default_value = "selected"
    radius = nodes.new("ShaderNodeMath")
    radius.operation = "MULTIPLY_ADD"
    radius.inputs[1].default_value = 0.012  # constraints: 2 cm spheres, others 8 mm
    radius.inputs[2].default_value = 0.008
    instance = nodes.new("GeometryNodeInstanceOnPoints")
    instance.inputs["Pick Instance"].default_value = True
    links.new(group_in.outputs["Geometry"], instance.inputs["Points"])
    links.new(palette.outputs["Instances"], instance.inputs["Instance"])
    links.new(_attribute_output(bin_index), instance.inputs["Instance Index"])
    links.new(_attribute_output(selected), radius.inputs[0])
    links.new(radius.outputs["Value"], instance.inputs["Scale"])
    links.new(instance.outputs["Instances"], group_out.inputs["Geometry"])
    modifier = obj.modifiers.new("MeshCap Points", "NODES")
    modifier.node_group = tree


def upgrade_display(scene):
    """Tracks saved by an earlier MeshCap (a point cloud, grey in Solid shading, and rendered)
    get today's display: the instanced spheres, hidden from renders. Returns whether it did."""
    obj = tracks_object()
    if obj is None or "meshcap_frames" not in obj:
        return False
    display = [m for m in obj.modifiers if m.type == "NODES"]
    if any(m.node_group is not None and any(n.bl_idname == "GeometryNodeGeometryToInstance"
                                            for n in m.node_group.nodes) for m in display):
        return False
    for modifier in display:
        group = modifier.node_group
        obj.modifiers.remove(modifier)
        if group is not None and group.users == 0:
            bpy.data.node_groups.remove(group)
    _add_point_display(obj)
    obj.hide_render = True
    update_colours(scene)
    return True


def _attribute_output(node):
    # One "Attribute" output per data type; only the chosen type's is enabled.
    return next(o for o in node.outputs if o.name == "Attribute" and o.enabled)


def _bin_material(name, rgba):
    """The Solid view shows the bin's colour (diffuse_color); Material Preview and Rendered the
    point's exact colour, which Instance on Points keeps as an attribute of each instance."""
    material = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    material.diffuse_color = tuple(float(c) for c in rgba)
    material.use_nodes = True
    nodes = material.node_tree.nodes
    attribute = nodes.get("MeshCap Colour") or nodes.new("ShaderNodeAttribute")
    attribute.name = "MeshCap Colour"
    attribute.attribute_name = COLOUR
    attribute.attribute_type = "INSTANCER"
    shader = nodes.get("Principled BSDF")
    if shader is not None:
        shader.inputs["Base Color"].default_value = tuple(float(c) for c in rgba)
        material.node_tree.links.new(attribute.outputs["Color"], shader.inputs["Base Color"])
    return material


def register():
    bpy.app.handlers.frame_change_post.append(on_frame_change)


def unregister():
    if on_frame_change in bpy.app.handlers.frame_change_post:
        bpy.app.handlers.frame_change_post.remove(on_frame_change)
