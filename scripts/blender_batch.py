"""Run inside Blender: optionally install + enable the MeshCap add-on from a zip, then run the
add-on's headless batch (meshcap.batch) with the remaining arguments.

  blender -b --factory-startup --python scripts/blender_batch.py -- \
      --install build/meshcap-addon-0.1.0.zip --capture CAPTURE --save OUT.blend

Exits as the batch does (2 bad input, 1 failed), with or without --python-exit-code.
"""

import os
import sys

import addon_utils
import bpy


def _fail(message, status=2):
    print(f"meshcap: error: {message}", file=sys.stderr)
    sys.exit(status)


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if "--install" in argv:
        at = argv.index("--install")
        if at + 1 >= len(argv):
            _fail("--install needs the add-on's zip")
        zip_path = argv[at + 1]
        del argv[at:at + 2]
        if not os.path.isfile(zip_path):
            _fail(f"--install '{zip_path}': no such file")
        try:
            result = bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
        except RuntimeError as error:
            _fail(f"--install '{zip_path}': {' '.join(str(error).split())}")
        if "FINISHED" not in result:
            _fail(f"--install '{zip_path}': the add-on was not installed")
    errors = []
    if addon_utils.enable("meshcap", default_set=True, handle_error=errors.append) is None:
        _fail(f"cannot enable the MeshCap add-on: {errors[0] if errors else 'not installed'}")
    if "--only-install" in argv:
        return
    import meshcap.batch

    meshcap.batch.main(argv)


main()
