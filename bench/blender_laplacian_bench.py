"""Deformation speed, side by side in one Blender process: Blender's Laplacian Deform modifier
(Repeat 1, anchors driven by Hook modifiers on empties, as an artist sets it up) against
MeshCap's LaplacianDeformer on the same mesh, anchors and motion.

  blender -b --factory-startup --python bench/blender_laplacian_bench.py -- \
      [--scan blend_samples/cesium_walk/scan.obj] [--levels 2] [--anchors 50] [--frames 30] \
      [--json out/bench/deform_vs_blender.json]

Needs the add-on installed (scripts/bench.sh does it) for meshcap._core.
"""

import argparse
import json
import math
import os
import sys
import time

import bpy
import numpy as np


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    parser = argparse.ArgumentParser()
    parser.add_argument("--scan", default="blend_samples/cesium_walk/scan.obj")
    parser.add_argument("--levels", type=int, default=2, help="simple subdivision levels")
    parser.add_argument("--anchors", type=int, default=50)
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--json")
    return parser.parse_args(argv)


def dense_scan(path, levels):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.obj_import(filepath=path, forward_axis="Y", up_axis="Z")
    obj = bpy.context.selected_objects[0]
    bpy.context.view_layer.objects.active = obj
    if levels:
        modifier = obj.modifiers.new("subdivide", "SUBSURF")
        modifier.subdivision_type = "SIMPLE"
        modifier.levels = modifier.render_levels = levels
        bpy.ops.object.modifier_apply(modifier=modifier.name)
    modifier = obj.modifiers.new("triangulate", "TRIANGULATE")
    bpy.ops.object.modifier_apply(modifier=modifier.name)
    return obj


def mesh_arrays(obj):
    mesh = obj.data
    V = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", V)
    F = np.empty(len(mesh.polygons) * 3, dtype=np.int32)
    mesh.polygons.foreach_get("vertices", F)
    return V.reshape(-1, 3).astype(np.float64), F.reshape(-1, 3)


def farthest_points(V, count, seed=0):
    chosen = [int(np.random.default_rng(seed).integers(len(V)))]
    distance = np.linalg.norm(V - V[chosen[0]], axis=1)
    for _ in range(count - 1):
        chosen.append(int(np.argmax(distance)))
        distance = np.minimum(distance, np.linalg.norm(V - V[chosen[-1]], axis=1))
    return chosen


def motion(reference, frame):
    """A smooth non-rigid motion of the anchors: a twist about the vertical axis growing with
    height, a sway, and a lift."""
    centre = reference.mean(axis=0)
    p = reference - centre
    height = (p[:, 2] - p[:, 2].min()) / max(np.ptp(p[:, 2]), 1e-9)
    angle = 0.6 * math.sin(0.2 * frame) * height
    c, s = np.cos(angle), np.sin(angle)
    out = p.copy()
    out[:, 0] = c * p[:, 0] - s * p[:, 1]
    out[:, 1] = s * p[:, 0] + c * p[:, 1]
    out[:, 0] += 0.05 * math.sin(0.3 * frame) * height
    out[:, 2] += 0.02 * frame / 10.0
    return out + centre


def blender_modifier(obj, anchors, reference, frames):
    group = obj.vertex_groups.new(name="anchors")
    group.add(anchors, 1.0, "REPLACE")
    empties = []
    for i, vertex in enumerate(anchors):
        empty = bpy.data.objects.new(f"anchor{i:02d}", None)
        bpy.context.scene.collection.objects.link(empty)
        empty.location = reference[i]
        hook = obj.modifiers.new(f"hook{i:02d}", "HOOK")
        hook.object = empty
        hook.vertex_indices_set([vertex])
        empties.append(empty)
    laplacian = obj.modifiers.new("laplacian", "LAPLACIANDEFORM")
    laplacian.vertex_group = "anchors"
    laplacian.iterations = 1
    bpy.context.view_layer.objects.active = obj
    with bpy.context.temp_override(object=obj, active_object=obj):
        bpy.ops.object.laplaciandeform_bind(modifier="laplacian")
    depsgraph = bpy.context.evaluated_depsgraph_get()
    count = len(obj.data.vertices)
    out = np.empty(count * 3, dtype=np.float32)
    times = []
    for frame in range(frames):
        targets = motion(reference, frame + 1)
        for empty, target in zip(empties, targets):
            empty.location = target
        start = time.perf_counter()
        depsgraph.update()
        evaluated = obj.evaluated_get(depsgraph)
        evaluated.data.vertices.foreach_get("co", out)
        times.append(time.perf_counter() - start)
    return times


def meshcap_deformer(V, F, anchors, reference, frames):
    from meshcap import _core

    deformer = _core.LaplacianDeformer()
    start = time.perf_counter()
    deformer.precompute(V, F, anchors)
    precompute = time.perf_counter() - start
    confidence = np.ones(len(anchors))
    times = []
    for frame in range(frames):
        targets = motion(reference, frame + 1)
        start = time.perf_counter()
        deformer.solve(targets, confidence)
        times.append(time.perf_counter() - start)
    return precompute, times


def main():
    args = parse_args()
    obj = dense_scan(os.path.abspath(args.scan), args.levels)
    V, F = mesh_arrays(obj)
    anchors = farthest_points(V, args.anchors)
    reference = V[anchors]
    ours_precompute, ours = meshcap_deformer(V, F, anchors, reference, args.frames)
    theirs = blender_modifier(obj, anchors, reference, args.frames)
    # The first modifier evaluation after binding includes its factorisation: report it apart.
    blender_first, theirs = theirs[0], theirs[1:]
    result = {
        "vertices": int(len(V)), "triangles": int(len(F)), "anchors": len(anchors),
        "frames": args.frames,
        "meshcap_precompute_s": ours_precompute,
        "meshcap_ms_per_frame": 1000 * float(np.median(ours)),
        "meshcap_fps": 1.0 / float(np.median(ours)),
        "blender_first_frame_s": blender_first,
        "blender_ms_per_frame": 1000 * float(np.median(theirs)),
        "blender_fps": 1.0 / float(np.median(theirs)),
    }
    result["speedup"] = result["blender_ms_per_frame"] / result["meshcap_ms_per_frame"]
    print(f"MeshCap bench: deformation, {result['triangles']} triangles, "
          f"{result['vertices']} vertices, {len(anchors)} anchors, {args.frames} frames")
    print(f"MeshCap bench:   meshcap  {result['meshcap_ms_per_frame']:8.2f} ms/frame "
          f"({result['meshcap_fps']:.0f} fps), precompute {ours_precompute:.2f} s")
    print(f"MeshCap bench:   blender  {result['blender_ms_per_frame']:8.2f} ms/frame "
          f"({result['blender_fps']:.1f} fps), first frame {blender_first:.2f} s")
    print(f"MeshCap bench:   speed-up {result['speedup']:.1f}x")
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)


main()
