"""Headless batch: import a capture (cameras, fps, frame range) and its scan, save a .blend.

  blender -b --python-expr "import meshcap.batch; meshcap.batch.main()" -- \
      --capture CAPTURE --save OUT.blend

(with the add-on installed and enabled; scripts/blender_batch.py also installs it from a zip).
"""

import argparse
import os
import sys


def parse_args(argv=None):
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    parser = argparse.ArgumentParser(prog="meshcap.batch", description=__doc__.splitlines()[0])
    parser.add_argument("--capture", required=True, help="capture folder (SPEC section 1)")
    parser.add_argument("--scan", help="scan to animate (default: the capture's scan.obj/ply)")
    parser.add_argument("--save", required=True, help=".blend file to write")
    return parser.parse_args(argv)


def main(argv=None):
    import bpy

    args = parse_args(argv)
    capture = os.path.abspath(args.capture)
    scene = bpy.context.scene
    # Start from an empty scene: the factory cube, light and camera are not part of a capture.
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)

    def run(operator, **kwargs):
        result = operator(**kwargs)
        if "FINISHED" not in result:
            raise SystemExit(f"MeshCap: {operator.idname_py()} failed on {capture}")

    scene.meshcap.capture_dir = capture
    run(bpy.ops.meshcap.import_capture, directory=capture)
    scan = args.scan
    if scan is None:
        for name in ("scan.obj", "scan.ply"):
            if os.path.isfile(os.path.join(capture, name)):
                scan = os.path.join(capture, name)
    if scan:
        run(bpy.ops.meshcap.import_scan, filepath=os.path.abspath(scan))
    out = os.path.abspath(args.save)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=out)
    print(f"MeshCap: {scene.meshcap.capture_cameras} cameras, {scene.meshcap.capture_frames} "
          f"frames; saved {out}")
