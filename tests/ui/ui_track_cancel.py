"""Run in Blender's real UI (xvfb-run blender --factory-startup --enable-event-simulate
--python tests/ui/ui_track_cancel.py): the MeshCap panel draws with its buttons, Track runs in
the background with a progress bar, Esc cancels it; a screenshot of the panel is saved.
Exits 0 on success, 1 otherwise."""

import faulthandler
import os
import shutil
import sys
import time
import traceback

# Blender's own crash report has no backtrace in this build: dump every Python thread's stack.
faulthandler.enable(all_threads=True)

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "blender"))
import harness  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
import xvfb_screen  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

OUT = os.environ.get("MESHCAP_UI_OUT", os.path.join(harness.SOURCE_DIR, "build", "ui"))
state = {"step": 0, "seen_progress": 0.0, "ticks": 0, "failed": None}
START = time.monotonic()


def log(text):
    """Flushed at once: if Blender dies, the log shows how far the test got."""
    print(f"MeshCap UI test {time.monotonic() - START:6.1f} s: {text}", flush=True)


def step():
    try:
        return _step()
    except Exception:  # report and quit: a timer's exception would only be printed
        state["failed"] = traceback.format_exc()
        log(state["failed"])
        bpy.ops.wm.quit_blender()
        return None


def _step():
    window, area = harness.view3d()
    state["ticks"] += 1
    if state["step"] == 0:
        harness.close_splash(window)
        harness.install_addon()
        log("add-on installed, splash closed")
        settings = bpy.context.scene.meshcap
        area.spaces.active.show_region_ui = True
        state["step"] = 0.5
        return 1.0
    if state["step"] == 0.5:
        harness.click_meshcap_tab(window, area)
        settings = bpy.context.scene.meshcap
        settings.capture_dir = harness.SAMPLE
        bpy.ops.meshcap.import_capture(directory=harness.SAMPLE)
        # A fresh cache every run: resuming an earlier run's could finish before Esc.
        cache = os.path.join(OUT, "cache")
        shutil.rmtree(cache, ignore_errors=True)
        settings.cache_dir = cache
        log("MeshCap tab clicked, capture imported")
        state["step"] = 1
        return 1.0
    settings = bpy.context.scene.meshcap
    if state["step"] == 1:
        with bpy.context.temp_override(window=window, area=area):
            bpy.ops.meshcap.track("INVOKE_DEFAULT")
        log("Track invoked")
        state["step"] = 2
        return 0.5
    if state["step"] == 2:
        state["seen_progress"] = max(state["seen_progress"], settings.progress)
        if settings.running and settings.progress > 0:
            state.setdefault("progress_tick", state["ticks"])
        # Two ticks later, once the panels have redrawn and slid to their new layout.
        if settings.running and state["ticks"] >= state.get("progress_tick", 1e9) + 2:
            os.makedirs(OUT, exist_ok=True)
            screenshot(window, area, os.path.join(OUT, "meshcap_panel.png"))
            log(f"screenshot at {settings.progress:.0f}%, pressing Esc")
            window.event_simulate(type="ESC", value="PRESS")
            window.event_simulate(type="ESC", value="RELEASE")
            state["step"] = 3
        if not settings.running and "progress_tick" in state:
            raise RuntimeError("tracking ended before the screenshot (two ticks after progress)")
        if state["ticks"] > 400:
            raise RuntimeError("tracking never reported progress")
        return 0.2
    if state["step"] == 3:
        if settings.running:
            if state["ticks"] > 600:
                raise RuntimeError("Esc did not cancel tracking")
            return 0.2
        assert "cancelled" in settings.status, settings.status
        log(f"progress seen {state['seen_progress']:.0f}%, status '{settings.status}'")
        print("1 passed, 0 failed", flush=True)
        bpy.ops.wm.quit_blender()
        return None
    return None


def screenshot(window, area, path):
    """From Xvfb's framebuffer file when the test runs under ctest (see xvfb_screen), else
    Blender's own screenshot."""
    fbdir = os.environ.get("MESHCAP_UI_FBDIR")
    if not fbdir:
        with bpy.context.temp_override(window=window, area=area):
            bpy.ops.screen.screenshot(filepath=path)
        return
    rgb = xvfb_screen.save_screen(fbdir, path)
    # The screen must show Blender's UI, not a blank or torn buffer: a 1600 x 900 image with
    # many distinct colours.
    if rgb.shape != (900, 1600, 3) or len(np.unique(rgb.reshape(-1, 3), axis=0)) < 50:
        raise RuntimeError(f"the screen read from {fbdir} is {rgb.shape} with "
                           f"{len(np.unique(rgb.reshape(-1, 3), axis=0))} colours")


def on_exit():
    if state["failed"] or state["step"] != 3:
        os._exit(1)


import atexit  # noqa: E402

atexit.register(on_exit)
bpy.app.timers.register(step, first_interval=1.0)
