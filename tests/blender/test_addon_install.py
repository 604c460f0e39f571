"""The built zip installs into a fresh profile, registers its operators, panel and settings,
loads the native core inside Blender, and unregisters cleanly."""

import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

import addon_utils  # noqa: E402
import bpy  # noqa: E402

OPERATORS = ("meshcap.import_capture", "meshcap.import_scan", "meshcap.track",
             "meshcap.align_scan", "meshcap.bake", "meshcap.evaluate")
PANELS = ("MESHCAP_PT_capture", "MESHCAP_PT_tracking", "MESHCAP_PT_deform", "MESHCAP_PT_results")


def _operator_registered(idname):
    module, name = idname.split(".")
    return hasattr(getattr(bpy.ops, module), name) and hasattr(
        bpy.types, f"{module.upper()}_OT_{name}")


def test_install_enable_and_disable():
    installed = harness.install_addon()
    assert os.path.isfile(os.path.join(installed, "__init__.py"))
    assert any(f.startswith("_core") and f.endswith(".so") for f in os.listdir(installed))
    for idname in OPERATORS:
        assert _operator_registered(idname), idname
        assert getattr(bpy.ops.meshcap, idname.split(".")[1]).idname_py() == idname
    for panel in PANELS:
        assert getattr(bpy.types, panel).bl_idname == panel
    assert hasattr(bpy.types.Scene, "meshcap")
    assert bpy.context.scene.meshcap.frame_offset == 1

    import meshcap._core as core

    # The panel's defaults are the C++ defaults.
    settings = bpy.context.scene.meshcap
    for name, value in core.defaults().items():
        if hasattr(settings, name):
            got = getattr(settings, name)
            assert (got == value if isinstance(value, str) else abs(got - value) < 1e-6), (
                name, got, value)

    capture = core.open_capture(harness.SAMPLE)
    assert len(capture.cameras) == 8, len(capture.cameras)

    addon_utils.disable("meshcap", default_set=True)
    for idname in OPERATORS:
        assert not _operator_registered(idname), idname
    for panel in PANELS:
        assert not hasattr(bpy.types, panel), panel
    assert not hasattr(bpy.types.Scene, "meshcap")
    assert not any(h.__module__.startswith("meshcap") for h in bpy.app.handlers.frame_change_post)

    # Enabling again after a disable works (no stale registrations).
    addon_utils.enable("meshcap", default_set=True)
    assert _operator_registered(OPERATORS[0])


harness.run(dict(globals()))
