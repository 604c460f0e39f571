"""Headless batch: import a capture and its scan, track, align, bake shape keys, evaluate, save
a .blend and render a preview strip (input frame | animated scan, for a few frames).

  blender -b --python-expr "import meshcap.batch; meshcap.batch.main()" -- \
      --capture CAPTURE --save OUT.blend [--scan SCAN] [--frames a:b] [--preview OUT.png]
      [--mesh-cache [PC2]]

(with the add-on installed and enabled; scripts/blender_batch.py also installs it from a zip).
Exits as the CLI does: 2 for bad input (a bad argument included), 1 for a failed computation,
with one line on stderr; a previous OUT.blend and its PC2 stay as they were unless the batch
succeeds. An unusable --save is refused before any work.
"""

import argparse
import json
import os
import sys
import traceback

from .core.text import count

BAD_INPUT, FAILED = 2, 1  # exit statuses, the CLI's


class BatchError(Exception):
    """Ends the batch with `status` and one line saying why."""

    def __init__(self, message, status=BAD_INPUT):
        super().__init__(message)
        self.status = status


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # a bad argument is bad input, one line like the CLI's
        raise BatchError(message)


def parse_frames(text):
    """--frames a:b as the CLI reads it: (a, b), a empty = 0, b empty = None (to the end)."""
    from . import _core
    try:
        first, end = _core.parse_frames(text)
    except ValueError as error:
        raise BatchError(str(error)) from None
    # The Frame Range settings hold no negative frame, and their End 0 means "to the end".
    if first < 0 or (end is not None and end <= first):
        raise BatchError(f"--frames '{text}': expected a:b with 0 <= a < b")
    return first, end


def parse_args(argv=None):
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    parser = _Parser(prog="meshcap.batch", description=__doc__.splitlines()[0])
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
    args = parser.parse_args(argv)
    if args.frames:
        args.frames = parse_frames(args.frames)
    return args


def _message(error):
    """An operator's ERROR report as bpy.ops raises it ("Error: MeshCap: ..."), on one line."""
    text = " ".join(str(error).split())
    for prefix in ("Error: ", "MeshCap: "):
        if text.startswith(prefix):
            text = text[len(prefix):]
    return text


def _run(operator, what, **kwargs):
    from .blender import pipeline_ops

    pipeline_ops.clear_last_error()
    try:
        result = operator(**kwargs)
    except RuntimeError as error:
        # What the operator caught tells bad input (ValueError) from a failed computation.
        cause = pipeline_ops.last_error()
        status = BAD_INPUT if cause is None or isinstance(cause, ValueError) else FAILED
        raise BatchError(_message(error), status) from None
    if "FINISHED" not in result:
        raise BatchError(f"{what} did not finish ({', '.join(sorted(result))})", FAILED)


def main(argv=None):
    """The batch; exits with status 2 (bad input) or 1 (failed) and one line on stderr, with
    or without Blender's --python-exit-code."""
    try:
        _main(argv)
    except BatchError as error:
        word = "error" if error.status == BAD_INPUT else "failed"
        print(f"meshcap: {word}: {error}", file=sys.stderr)
        sys.stderr.flush()
        sys.exit(error.status)
    except Exception:  # a bug: its traceback, and still a failed status
        traceback.print_exc()
        sys.exit(FAILED)
    finally:
        for path in _PARTIAL.pop("paths", ()):
            if os.path.exists(path):
                os.remove(path)


_PARTIAL = {}  # the working copy of the running batch's .blend (and Blender's backup of it)


def _main(argv):
    import bpy

    args = parse_args(argv)
    capture = os.path.abspath(args.capture)
    if not os.path.isdir(capture):
        raise BatchError(f"--capture '{args.capture}': no such folder")
    scene = bpy.context.scene
    # Start from an empty scene: the factory cube, light and camera are not part of a capture.
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    out = os.path.abspath(args.save)
    # Saved beside OUT.blend at once, so the cache and a relative PC2 land there, but under a
    # working name: OUT.blend itself is only written once everything has worked. That first
    # save also proves the folder writable, before any work.
    partial = _working_name(out, ".blend")
    _PARTIAL["paths"] = [partial, partial + "1"]
    _check_save_target(args.save, out, partial)

    settings = scene.meshcap
    settings.capture_dir = capture
    settings.flow = args.flow
    settings.fit = args.fit
    if args.cache:
        settings.cache_dir = os.path.abspath(args.cache)
    if args.mesh_cache is not None:
        settings.bake_mode = "MESH_CACHE"
    if args.frames:
        settings.use_frame_range = True
        first, end = args.frames
        settings.frame_begin, settings.frame_end = first, end or 0  # End 0: to the end
    settings.trim = args.trim
    _run(bpy.ops.meshcap.import_capture, "Import Capture", directory=capture)
    if args.preview:
        _check_preview(args, bpy.data.objects)
    scan = args.scan
    if scan is None:
        for name in ("scan.obj", "scan.ply"):
            if os.path.isfile(os.path.join(capture, name)):
                scan = os.path.join(capture, name)
    if scan is None:
        raise BatchError(f"{capture} has no scan.obj or scan.ply; give --scan")
    _run(bpy.ops.meshcap.import_scan, "Import Scan", filepath=os.path.abspath(scan))
    pc2 = None
    if args.mesh_cache is not None:
        from .blender import pipeline_ops

        pc2 = _stage_pc2(settings, pipeline_ops.scan_object(bpy.context), args.mesh_cache)
    _run(bpy.ops.meshcap.track, "Track")
    print(settings.status)
    _run(bpy.ops.meshcap.align_scan, "Align Scan")
    _run(bpy.ops.meshcap.bake, "Bake")
    _run(bpy.ops.meshcap.evaluate, "Evaluate")
    summary = json.loads(settings.metrics_json)["summary"]
    print(f"MeshCap: {count(settings.trajectories, 'trajectory', 'trajectories')}, "
          f"{count(settings.selected, 'constraint')}, {count(settings.baked_frames, 'frame')} "
          f"baked; overlap {100 * summary['overlap']:.1f}%, "
          f"volume change {100 * summary['volume_change']:.1f}%, triangle quality "
          f"{summary['triangle_quality']:.3f}")
    if pc2 is not None:  # the saved file plays the PC2 where it ends up
        from .blender import mesh_cache

        modifier = mesh_cache.meshcap_modifier(settings.scan)
        settings.pc2_path, modifier.filepath = pc2["setting"], pc2["final"]
    _save(args.save, partial)  # without the preview's render setup
    if pc2 is not None:  # the preview plays the new frames, still under their working name
        modifier.filepath = pc2["staged"]
    if args.preview:
        from .blender import preview

        try:
            path = preview.render_strip(scene, os.path.abspath(args.preview),
                                        args.preview_camera, args.preview_frames)
        except (RuntimeError, OSError, ValueError) as error:  # ValueError: the capture reader
            raise BatchError(_message(error), FAILED) from None
        print(f"MeshCap: preview {path}")
    try:
        if pc2 is not None:
            os.replace(pc2["staged"], pc2["absolute"])
            print(f"MeshCap: mesh cache {pc2['absolute']}")
        os.replace(partial, out)
    except OSError as error:
        raise BatchError(f"--save '{args.save}': {error.strerror}: {error.filename}") from None
    print(f"MeshCap: saved {out}")


def _working_name(path, suffix):
    """A hidden name beside `path` for this batch's copy of it, renamed into place at the end."""
    stem = os.path.splitext(os.path.basename(path))[0]
    return os.path.join(os.path.dirname(path), f".{stem}.partial-{os.getpid()}{suffix}")


def _save(argument, partial):
    import bpy

    try:
        bpy.ops.wm.save_as_mainfile(filepath=partial)
    except RuntimeError as error:  # "Cannot open file <working name>@ for writing: <why>"
        why = _message(error).rsplit(": ", 1)[-1]
        raise BatchError(f"--save '{argument}': cannot write a file in "
                         f"{os.path.dirname(partial)} ({why})") from None


def _make_folder(flag, argument, folder):
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as error:
        raise BatchError(f"{flag} '{argument}': cannot create the folder {folder} "
                         f"({error.strerror})") from None


def _check_preview(args, objects):
    """--preview's file and camera, before any work: a typo must not cost a whole run."""
    if args.preview_frames < 1:
        raise BatchError(f"--preview-frames {args.preview_frames}: must be at least 1")
    cameras = [o["meshcap_camera"] for o in objects if o.type == "CAMERA" and o.get("meshcap_camera")]
    if args.preview_camera is not None and args.preview_camera not in cameras:
        raise BatchError(f"--preview-camera '{args.preview_camera}': not a camera of the capture "
                         f"({', '.join(cameras)})")
    path = os.path.abspath(args.preview)
    folder = os.path.dirname(path)
    if os.path.isdir(path):
        raise BatchError(f"--preview '{args.preview}': is a folder, not a .png file")
    _make_folder("--preview", args.preview, folder)  # as --save's, once the rest is known good
    if not os.access(folder, os.W_OK):
        raise BatchError(f"--preview '{args.preview}': cannot write into {folder}")


def _check_save_target(argument, out, partial):
    """OUT.blend must be a file in a folder that exists (or can be made) and takes files."""
    folder = os.path.dirname(out)
    if os.path.isdir(out):
        raise BatchError(f"--save '{argument}': is a folder, not a .blend file")
    _make_folder("--save", argument, folder)
    _save(argument, partial)


def _stage_pc2(settings, obj, argument):
    """Points the bake at a working copy of the PC2 (default: beside OUT.blend), so that a failed
    batch leaves the previous run's file as it was, and a previous OUT.blend playing it."""
    from .blender import mesh_cache

    setting = os.path.abspath(argument) if argument else ""
    final, absolute = mesh_cache.resolve(setting, obj)
    if os.path.isdir(absolute):
        raise BatchError(f"--mesh-cache '{argument or final}': is a folder, not a PC2 file")
    staged = _working_name(absolute, ".pc2")
    _PARTIAL["paths"].append(staged)
    settings.pc2_path = staged
    return {"setting": setting, "final": final, "absolute": absolute, "staged": staged}
