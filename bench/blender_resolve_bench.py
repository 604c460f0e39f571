"""Single-frame re-solve after a hand correction, on the sample scan, in Blender: the first
Re-solve (which factors the constraint set), then the kept factorisation (operator end to end:
reading the handles, planning, solving, writing the shape key; and the native solve alone), next
to the bake's time per frame and Blender's Laplacian Deform figures (ANCHORS.md).

  blender -b --factory-startup --python bench/blender_resolve_bench.py -- [--repeat 30]
      [--json out/bench/resolve.json]

Needs the add-on installed (scripts/bench.sh does it) for meshcap._core.
"""

import argparse
import json
import os
import statistics
import sys
import time

import bpy

SOURCE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(SOURCE_DIR, "tests", "blender"))
import sample_tracks  # noqa: E402

SAMPLE = os.path.join(SOURCE_DIR, "blend_samples", "cesium_walk")
FRAMES = 24


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=30)
    parser.add_argument("--json")
    return parser.parse_args(argv)


def main():
    args = parse_args()
    import addon_utils

    addon_utils.enable("meshcap", default_set=True)
    from meshcap.blender import handles, track_store
    from meshcap.core import edits

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    settings = scene.meshcap
    bpy.ops.meshcap.import_scan(filepath=os.path.join(SAMPLE, "scan.obj"))
    tracks, _ = sample_tracks.make_tracks(sample_tracks.ground_truth(SAMPLE, FRAMES))
    track_store.store(scene, tracks)
    settings.t_dist = 0.12
    start = time.perf_counter()
    bpy.ops.meshcap.bake()
    bake_s = time.perf_counter() - start
    bpy.ops.meshcap.create_handles()
    handle = handles.handle_objects()[3]
    k = FRAMES // 2
    scene.frame_set(k + settings.frame_offset)
    handle.location.x += 0.05
    handle.keyframe_insert("location", frame=k + settings.frame_offset)

    handles.clear_cache()
    start = time.perf_counter()
    bpy.ops.meshcap.resolve(mode="CURRENT")
    first_ms = 1000 * (time.perf_counter() - start)
    operator_ms = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        bpy.ops.meshcap.resolve(mode="CURRENT")
        operator_ms.append(1000 * (time.perf_counter() - start))

    # The native solve alone, with the deformer and plan that handles.solve_rows uses.
    edit = scene.meshcap_edit
    state = handles.read_state(scene)
    plan = edits.plan_frame(state[0], k, edit.blend_window, state[2])
    V, F = handles.pipeline_ops.scan_arrays(settings.scan)
    deformer = handles.deformer_for(V, F, state[0], plan, handles.baked_deform_options(settings))
    base = deformer.weights(plan.positions, plan.confidence)
    weights = edits.final_weights(plan, base, edits.edit_weight(base, edit.edit_weight))
    native_ms = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        deformer.solve_weighted(plan.positions, weights, plan.pinned.tolist())
        native_ms.append(1000 * (time.perf_counter() - start))

    result = {
        "vertices": len(settings.scan.data.vertices),
        "triangles": len(settings.scan.data.loop_triangles),
        "handles": len(handles.handle_objects()),
        "bake_ms_per_frame": 1000 * bake_s / FRAMES,
        "first_resolve_ms": first_ms,
        "resolve_ms_median": statistics.median(operator_ms),
        "resolve_ms_min": min(operator_ms),
        "native_solve_ms_median": statistics.median(native_ms),
    }
    print(f"MeshCap bench: re-solve one frame of the sample ({result['vertices']} vertices, "
          f"{result['handles']} handles), median of {args.repeat}")
    print(f"MeshCap bench:   first Re-solve (factors the constraint set) {first_ms:8.1f} ms")
    print(f"MeshCap bench:   Re-solve Frame, operator end to end      {result['resolve_ms_median']:8.1f} ms"
          f" (min {result['resolve_ms_min']:.1f})")
    print(f"MeshCap bench:   native solve_weighted alone              "
          f"{result['native_solve_ms_median']:8.1f} ms")
    print(f"MeshCap bench:   Bake, per frame (selection, factor, solve) "
          f"{result['bake_ms_per_frame']:6.1f} ms")
    print("MeshCap bench:   peer, Blender Laplacian Deform per frame (ANCHORS.md): 76-110 ms "
          "at 63k triangles, 225 ms at 112k")
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)


main()
