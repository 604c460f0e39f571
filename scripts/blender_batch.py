"""Run inside Blender: optionally install + enable the MeshCap add-on from a zip, then run the
add-on's headless batch (meshcap.batch) with the remaining arguments.

  blender -b --factory-startup --python scripts/blender_batch.py -- \
      --install build/meshcap-addon-0.1.0.zip --capture CAPTURE --save OUT.blend
"""

import sys

import addon_utils
import bpy


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if "--install" in argv:
        at = argv.index("--install")
        zip_path = argv[at + 1]
        del argv[at:at + 2]
        bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    addon_utils.enable("meshcap", default_set=True, handle_error=None)
    if "--only-install" in argv:
        return
    import meshcap.batch

    meshcap.batch.main(argv)


main()
