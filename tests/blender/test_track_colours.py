"""MeshCap Tracks shows confidence in the default Solid view (Color: Material), which draws
each face in its material's viewport colour: the evaluated tracks are spheres whose materials'
diffuse_color follows the confidence ramp (red at T_CONF, green from 4 x T_CONF, grey where
unknown) at the current frame, and change with the frame."""

import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402
import sample_tracks  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_addon()
from meshcap.blender import track_store  # noqa: E402

RED, GREEN, GREY = (1.0, 0.0, 0.1), (0.0, 1.0, 0.1), (0.5, 0.5, 0.5)


def _tracks(t_conf):
    tracks, _ = sample_tracks.make_tracks(sample_tracks.ground_truth(harness.SAMPLE, 4), 60)
    confidence, positions = tracks["confidence"], tracks["positions"]
    confidence[:, 0:10] = t_conf
    confidence[:, 10:20] = 4.0 * t_conf
    confidence[:, 20:30] = 9.0 * t_conf
    confidence[:, 30:40] = 0.0
    confidence[2, 30:40] = 5.0 * t_conf   # frame 2: grey ones green, red ones unknown
    confidence[2, 0:10] = 0.0
    positions[confidence <= 0] = np.nan
    tracks["selected"][::7] = True        # larger spheres: same colours
    return tracks


def _shown(obj):
    """Per track, from the evaluated depsgraph: the diffuse_color (RGB) of the one material its
    instance's faces are drawn with, where it is drawn and its radius."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    N = len(obj.data.vertices)
    colour, where, radius = np.full((N, 3), np.nan), np.full((N, 3), np.nan), np.zeros(N)
    for instance in depsgraph.object_instances:
        if not instance.is_instance or instance.parent.original != obj:
            continue
        point = instance.persistent_id[1]  # the instance's index: checked by `where`
        assert instance.object.type == "MESH", "a point cloud: drawn in one material"
        mesh = instance.object.data
        index = np.empty(len(mesh.polygons), dtype=np.int32)
        mesh.polygons.foreach_get("material_index", index)
        assert len(index) and (index == index[0]).all() and np.isnan(colour[point, 0]), point
        colour[point] = mesh.materials[index[0]].diffuse_color[:3]
        where[point] = instance.matrix_world.translation
        radius[point] = instance.matrix_world.to_scale()[0]  # of a unit sphere
    assert not np.isnan(colour).any(), "tracks drawn without a material of their own"
    return colour, where, radius


def test_tracks_show_the_confidence_ramp_in_material_colours_at_each_frame():
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    t_conf = scene.meshcap.t_conf
    tracks = _tracks(t_conf)
    obj = track_store.store(scene, tracks)
    from meshcap.core import tracks as track_core

    held, _ = track_core.held_positions(tracks["positions"])
    for frame in (1, 2):
        scene.frame_set(frame + scene.meshcap.frame_offset)
        shown, where, radius = _shown(obj)
        assert np.allclose(where, held[frame], atol=1e-5), "instances not at their tracks"
        assert np.allclose(radius, np.where(tracks["selected"], 0.02, 0.008)), "constraints larger"
        confidence = tracks["confidence"][frame]
        ramp = track_core.confidence_colours(confidence, confidence > 0, t_conf)
        expected = {
            1: {(0, 10): RED, (10, 30): GREEN, (30, 40): GREY},
            2: {(0, 10): GREY, (10, 40): GREEN},
        }[frame]
        for (a, b), colour in expected.items():
            assert np.allclose(shown[a:b], colour, atol=1e-6), (frame, a, shown[a:b])
        # Elsewhere the nearest of the bins: within half a bin's step of the exact ramp.
        step = 1.0 / (track_store.BINS - 1)
        assert np.abs(shown[40:] - ramp[40:, :3]).max() <= step / 2 + 1e-6, frame
        assert np.ptp(shown[40:, 0]) > 0.2, "intermediate confidences all one colour"
        # Material Preview / Rendered read the exact colour from the points' attribute.
        exact = np.empty(len(confidence) * 4, dtype=np.float32)
        obj.data.attributes[track_store.COLOUR].data.foreach_get("color", exact)
        assert np.allclose(exact.reshape(-1, 4), ramp, atol=1e-6), frame


def test_a_changed_frame_offset_moves_the_tracks_with_their_colours():
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.meshcap.frame_offset = 1
    tracks = _tracks(scene.meshcap.t_conf)
    obj = track_store.store(scene, tracks)
    from meshcap.core import tracks as track_core

    held, _ = track_core.held_positions(tracks["positions"])
    scene.meshcap.frame_offset = 41
    for frame in (1, 2):  # frame 2 differs in position and colour (see _tracks)
        scene.frame_set(41 + frame)
        shown, where, _ = _shown(obj)
        assert np.allclose(where, held[frame], atol=1e-5), frame
        assert np.allclose(shown[30:40], GREEN if frame == 2 else GREY, atol=1e-6), frame


def test_tracks_of_an_earlier_file_get_the_coloured_display_on_load():
    # Files from before the spheres: a point-cloud display (grey in Solid shading), rendered.
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    obj = track_store.store(scene, _tracks(scene.meshcap.t_conf))
    old = [m for m in obj.modifiers if m.type == "NODES"]
    for modifier in old:
        obj.modifiers.remove(modifier)
    points = bpy.data.node_groups.new("MeshCap Tracks Points", "GeometryNodeTree")
    points.inputs.new("NodeSocketGeometry", "Geometry")
    points.outputs.new("NodeSocketGeometry", "Geometry")
    to_points = points.nodes.new("GeometryNodeMeshToPoints")
    points.links.new(points.nodes.new("NodeGroupInput").outputs["Geometry"],
                     to_points.inputs["Mesh"])
    points.links.new(to_points.outputs["Points"],
                     points.nodes.new("NodeGroupOutput").inputs["Geometry"])
    obj.modifiers.new("MeshCap Points", "NODES").node_group = points
    obj.hide_render = False
    path = os.path.join(tempfile.mkdtemp(prefix="meshcap_track_colours_"), "old.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = track_store.tracks_object()
    assert obj.hide_render
    assert "MeshCap Tracks Points" not in [g.name for g in bpy.data.node_groups
                                           if g.users and any(n.bl_idname ==
                                                              "GeometryNodeMeshToPoints"
                                                              for n in g.nodes)]
    scene = bpy.context.scene
    scene.frame_set(1 + scene.meshcap.frame_offset)
    shown, _, _ = _shown(obj)
    assert np.allclose(shown[0:10], RED, atol=1e-6) and np.allclose(shown[30:40], GREY, atol=1e-6)
    assert not track_store.upgrade_display(scene)  # once


harness.run(globals())
