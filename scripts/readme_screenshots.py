"""The README's screenshots of hand-correcting frames, taken from Blender's real UI.

  scripts/readme_screenshots.sh          (runs this under xvfb-run with a private profile)

Tracks the sample (frames 0..12, cached in out/screenshots/cache), aligns, bakes, creates the
handles, then moves one handle at a frame and re-solves it, saving a screenshot of the 3D
viewport with the MeshCap sidebar at each step into docs/images/ (downscaled, each < 300 KiB).
Exits non-zero when a step fails."""

import os
import sys
import traceback

SOURCE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(SOURCE_DIR, "tests", "blender"))
import harness  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

OUT = os.path.join(SOURCE_DIR, "docs", "images")
WORK = os.path.join(SOURCE_DIR, "out", "screenshots")
FRAMES = (0, 12)
EDIT_FRAME = 6   # capture frame the handle is moved at
MAX_WIDTH = 960  # [px] of the saved images
state = {"step": 0, "failed": None, "done": False}


def shoot(name, area):
    """Screenshot of the window, cropped to the 3D viewport (with its sidebar), downscaled."""
    window, _ = harness.view3d()
    raw = os.path.join(WORK, "window.png")
    with bpy.context.temp_override(window=window, area=area):
        bpy.ops.screen.screenshot(filepath=raw)
    image = bpy.data.images.load(raw, check_existing=False)
    width, height = image.size
    pixels = np.empty(width * height * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    bpy.data.images.remove(image)
    pixels = pixels.reshape(height, width, 4)
    crop = pixels[area.y:area.y + area.height, area.x:area.x + area.width]
    h, w = crop.shape[:2]
    out = bpy.data.images.new(name, w, h)
    out.pixels.foreach_set(np.ascontiguousarray(crop).ravel())
    if w > MAX_WIDTH:
        out.scale(MAX_WIDTH, round(h * MAX_WIDTH / w))
    # 32 levels per channel: indistinguishable on UI colours, and PNG compresses it 2-3x better.
    small = np.empty(out.size[0] * out.size[1] * 4, dtype=np.float32)
    out.pixels.foreach_get(small)
    out.pixels.foreach_set(np.round(small * 31.0) / 31.0)
    path = os.path.join(OUT, name)
    out.filepath_raw = path
    out.file_format = "PNG"
    bpy.context.scene.render.image_settings.compression = 100
    out.save()
    bpy.data.images.remove(out)
    size = os.path.getsize(path)
    print(f"MeshCap screenshot: {path} ({size // 1024} KiB)")
    if size >= 300 * 1024:
        raise RuntimeError(f"{path} is {size // 1024} KiB, over 300 KiB")


def key_coordinates(scan, blender_frame):
    from meshcap.core import bake

    block = scan.data.shape_keys.key_blocks[
        bake.key_name(blender_frame - bpy.context.scene.meshcap.frame_offset)]
    co = np.empty(len(block.data) * 3, dtype=np.float32)
    block.data.foreach_get("co", co)
    return co


def frame_view(area, centre, distance):
    space = area.spaces.active
    space.shading.type = "SOLID"
    space.shading.color_type = "OBJECT"
    space.overlay.show_floor = False
    space.show_region_toolbar = False
    region = space.region_3d
    region.view_perspective = "PERSP"
    region.view_location = centre
    region.view_distance = distance
    # Front view (looking along +Y, as cam00 sees the subject), slightly from above.
    from mathutils import Euler

    region.view_rotation = Euler((1.45, 0.0, 0.0)).to_quaternion()


def step():
    try:
        return _step()
    except Exception:  # a timer's exception would only be printed: report and quit
        state["failed"] = traceback.format_exc()
        print(state["failed"])
        bpy.ops.wm.quit_blender()
        return None


def _step():
    window, area = harness.view3d()
    if state["step"] == 0:
        harness.close_splash(window)
        harness.install_addon()
        area.spaces.active.show_region_ui = True
        state["step"] = 1
        return 1.0
    if state["step"] == 1:
        harness.click_meshcap_tab(window, area)
        for name in ("Cube", "Light", "Camera"):
            if name in bpy.data.objects:
                bpy.data.objects.remove(bpy.data.objects[name])
        scene = bpy.context.scene
        settings = scene.meshcap
        settings.capture_dir = harness.SAMPLE
        settings.cache_dir = os.path.join(WORK, "cache")
        settings.use_frame_range = True
        settings.frame_begin, settings.frame_end = FRAMES
        assert bpy.ops.meshcap.import_capture(directory=harness.SAMPLE) == {"FINISHED"}
        assert bpy.ops.meshcap.import_scan(
            filepath=os.path.join(harness.SAMPLE, "scan.obj")) == {"FINISHED"}
        assert bpy.ops.meshcap.track() == {"FINISHED"}
        assert bpy.ops.meshcap.align_scan() == {"FINISHED"}
        assert bpy.ops.meshcap.bake() == {"FINISHED"}
        assert bpy.ops.meshcap.create_handles() == {"FINISHED"}
        for obj in bpy.context.selected_objects:
            obj.select_set(False)
        edit = scene.meshcap_edit
        edit.frame_first = EDIT_FRAME - 2 + settings.frame_offset
        edit.frame_last = EDIT_FRAME + 2 + settings.frame_offset
        scene.camera = None
        bpy.data.collections["MeshCap Cameras"].hide_viewport = True
        bpy.data.objects["MeshCap Tracks"].hide_set(True)
        scene.frame_set(EDIT_FRAME + settings.frame_offset)
        from meshcap.blender import pipeline_ops

        V, _ = pipeline_ops.scan_arrays(settings.scan)
        frame_view(area, V.mean(axis=0), 2.6)
        state["step"] = 2
        return 1.0
    scene = bpy.context.scene
    settings = scene.meshcap
    from meshcap.blender import handles

    if state["step"] == 2:
        shoot("correct_handles.png", area)
        # The handle furthest along +x (the side of the head here): move it 6 cm out, key it.
        objects = handles.handle_objects()
        handle = max(objects, key=lambda o: o.matrix_world.translation.x)
        for obj in bpy.context.selected_objects:
            obj.select_set(False)
        handle.select_set(True)
        bpy.context.view_layer.objects.active = handle
        handle.location.x += 0.06
        handle.keyframe_insert("location", frame=scene.frame_current)
        handles.update_display(scene)
        frame_view(area, np.array(handle.location) - np.array([0.1, 0.0, 0.0]), 1.1)
        state["handle"] = handle.name
        state["step"] = 3
        return 1.0
    if state["step"] == 3:
        shoot("correct_moved.png", area)
        state["before"] = key_coordinates(settings.scan, scene.frame_current)
        with bpy.context.temp_override(window=window, area=area):
            bpy.ops.ed.undo_push(message="move handle")
            assert bpy.ops.meshcap.resolve("EXEC_DEFAULT", True, mode="CURRENT") == {"FINISHED"}
        state["after"] = key_coordinates(settings.scan, scene.frame_current)
        assert not np.array_equal(state["before"], state["after"])
        handles.update_display(scene)
        state["step"] = 4
        return 1.0
    if state["step"] == 4:
        shoot("correct_resolved.png", area)
        # Re-solve is one undo step (undo=True above pushes it as a click on the button does):
        # undo gives the old key back.
        with bpy.context.temp_override(window=window, area=area):
            bpy.ops.ed.undo()
        undone = key_coordinates(bpy.context.scene.meshcap.scan, bpy.context.scene.frame_current)
        assert np.array_equal(undone, state["before"]), "undo did not restore the key"
        print("MeshCap screenshot: undo of Re-solve restored the old shape key")
        state["done"] = True
        bpy.ops.wm.quit_blender()
        return None
    return None


def on_exit():
    if state["failed"] or not state["done"]:
        os._exit(1)


import atexit  # noqa: E402

os.makedirs(OUT, exist_ok=True)
os.makedirs(WORK, exist_ok=True)
atexit.register(on_exit)
bpy.app.timers.register(step, first_interval=1.0)
