"""Headless batch: import a capture and its scan, track, align, bake shape keys, evaluate, save
a .blend and render a preview strip (input frame | animated scan, for a few frames).

  blender -b --python-expr "import meshcap.batch; meshcap.batch.main()" -- \
      --capture CAPTURE --save OUT.blend [--scan SCAN] [--frames a:b] [--preview OUT.png]
      [--mesh-cache [PC2]]

(with the add-on installed and enabled; scripts/blender_batch.py also installs it from a zip).
"""

import argparse
import json
import os
import sys


def parse_args(argv=None):
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    parser = argparse.ArgumentParser(prog="meshcap.batch", description=__doc__.splitlines()[0])
    parser.add_argument("--capture", required=True, help="capture folder (SPEC section 1)")
    parser.add_argument("--scan", help="scan to animate (default: the capture's scan.obj/ply)")
    parser.add_argument("--save", required=True, help=".blend file to write")
    parser.add_argument("--frames", help="capture frames a:b to process (a .. b-1, either side "
                                         "may be empty; default all)")
    parser.add_argument("--trim", action="store_true",
                        help="cut cameras with different frame counts to the shortest")
    parser.add_argument("--cache", help="tracking cache folder (default next to the .blend)")
    parser.add_argument("--flow", choices=("fast", "brox"), default="fast")
    parser.add_argument("--fit", action="store_true",
                        help="silhouette fit after the feature solve (the panel's Silhouette Fit)")
    parser.add_argument("--mesh-cache", nargs="?", const="", default=None, metavar="PC2",
                        help="bake to a PC2 file played by a Mesh Cache modifier instead of "
                             "shape keys (default file: next to the .blend)")
    parser.add_argument("--preview", help="PNG strip: input frames above the animated scan")
    parser.add_argument("--preview-camera", default=None, help="camera of the preview")
    parser.add_argument("--preview-frames", type=int, default=4, help="frames in the strip")
    parser.add_argument("--skip-track", action="store_true", help=argparse.SUPPRESS)
    return parser.parse_args(argv)


def _run(operator, what, **kwargs):
    result = operator(**kwargs)
    if "FINISHED" not in result:
        raise SystemExit(f"MeshCap: {what} did not finish ({result})")


def main(argv=None):
    import bpy

    args = parse_args(argv)
    capture = os.path.abspath(args.capture)
    scene = bpy.context.scene
    # Start from an empty scene: the factory cube, light and camera are not part of a capture.
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    out = os.path.abspath(args.save)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=out)  # so that the cache lands beside it

    settings = scene.meshcap
    settings.capture_dir = capture
    settings.flow = args.flow
    settings.fit = args.fit
    if args.cache:
        settings.cache_dir = os.path.abspath(args.cache)
    if args.mesh_cache is not None:
        settings.bake_mode = "MESH_CACHE"
        settings.pc2_path = os.path.abspath(args.mesh_cache) if args.mesh_cache else ""
    if args.frames:
        a, b = args.frames.split(":")
        settings.use_frame_range = True
        settings.frame_begin, settings.frame_end = int(a or 0), int(b or 0)  # End 0: to the end
    settings.trim = args.trim
    _run(bpy.ops.meshcap.import_capture, "Import Capture", directory=capture)
    scan = args.scan
    if scan is None:
        for name in ("scan.obj", "scan.ply"):
            if os.path.isfile(os.path.join(capture, name)):
                scan = os.path.join(capture, name)
    if scan is None:
        raise SystemExit(f"MeshCap: {capture} has no scan.obj or scan.ply; give --scan")
    _run(bpy.ops.meshcap.import_scan, "Import Scan", filepath=os.path.abspath(scan))
    _run(bpy.ops.meshcap.track, "Track")
    print(settings.status)
    _run(bpy.ops.meshcap.align_scan, "Align Scan")
    _run(bpy.ops.meshcap.bake, "Bake")
    _run(bpy.ops.meshcap.evaluate, "Evaluate")
    summary = json.loads(settings.metrics_json)["summary"]
    print(f"MeshCap: {settings.trajectories} trajectories, {settings.selected} constraints, "
          f"{settings.baked_frames} frames baked; overlap {100 * summary['overlap']:.1f}%, "
          f"volume change {100 * summary['volume_change']:.1f}%, triangle quality "
          f"{summary['triangle_quality']:.3f}")
    bpy.ops.wm.save_as_mainfile(filepath=out)
    print(f"MeshCap: saved {out}")
    if args.preview:
        from .blender import preview

        path = preview.render_strip(scene, os.path.abspath(args.preview), args.preview_camera,
                                    args.preview_frames)
        print(f"MeshCap: preview {path}")
