"""Runs the test_* functions of a test file inside Blender and exits non-zero on failure.

Each ctest entry starts Blender with a private, empty user profile (BLENDER_USER_SCRIPTS,
BLENDER_USER_CONFIG set by tests/CMakeLists.txt); install_addon() installs the built zip there.
"""

import os
import shutil
import sys
import traceback

import addon_utils
import bpy

SOURCE_DIR = os.environ.get("MESHCAP_SOURCE_DIR", os.getcwd())
SAMPLE = os.path.join(SOURCE_DIR, "blend_samples", "cesium_walk")


def install_addon():
    """Installs build/meshcap-addon-*.zip into the test's profile and enables it."""
    zip_path = os.environ["MESHCAP_ADDON_ZIP"]
    scripts = bpy.utils.user_resource("SCRIPTS")
    if "blender_profiles" not in scripts:
        raise RuntimeError(f"refusing to install into a real user profile: {scripts}")
    shutil.rmtree(os.path.join(scripts, "addons", "meshcap"), ignore_errors=True)
    result = bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    assert result == {"FINISHED"}, result
    addon_utils.enable("meshcap", default_set=True, handle_error=_raise)
    return os.path.join(scripts, "addons", "meshcap")


def view3d():
    """The (window, area) of the first 3D viewport of the real UI (xvfb-run)."""
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                return window, area
    raise RuntimeError("no 3D viewport")


def close_splash(window):
    window.event_simulate(type="ESC", value="PRESS")
    window.event_simulate(type="ESC", value="RELEASE")


def click_meshcap_tab(window, area):
    """Clicks the sidebar's fourth tab (Item, Tool, View, MeshCap) as a user would: tabs sit at
    the region's right edge, about 46 px apart from the top, in the factory layout."""
    region = next(r for r in area.regions if r.type == "UI")
    x = region.x + region.width - 10
    y = region.y + region.height - 20 - 46 * 3 - 30
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)


def evaluated_world(obj):
    """The evaluated mesh (modifiers, shape keys) in world coordinates, #V x 3."""
    import numpy as np

    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    evaluated.to_mesh_clear()
    M = np.array(obj.matrix_world)
    return co.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]


def error_of(operator, **kwargs):
    """The message of the ERROR `operator` reports (Blender raises it for Python callers); an
    AssertionError when it goes ahead."""
    try:
        result = operator(**kwargs)
    except RuntimeError as error:
        return str(error)
    raise AssertionError(f"no error reported ({result})")


def _raise(error):
    raise error


def run(namespace):
    tests = [(name, f) for name, f in namespace.items() if name.startswith("test_") and callable(f)]
    failed = 0
    for name, function in tests:
        try:
            function()
            print(f"PASS {name}")
        except Exception:  # report every failure, then fail the run
            failed += 1
            print(f"FAIL {name}")
            traceback.print_exc()
    print(f"{len(tests) - failed} passed, {failed} failed")
    sys.stdout.flush()
    if failed or not tests:
        sys.exit(1)
