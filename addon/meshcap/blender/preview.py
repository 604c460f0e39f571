"""A preview strip: for a few baked frames, the input frame of one camera above the animated scan
rendered through the same Blender camera (Cycles on the CPU, which works without a display)."""

import os
import shutil
import tempfile

import bpy
import numpy as np

from ..core import bake
from . import mesh_cache, paths, track_store


def _pixels(image):
    width, height = image.size
    data = np.empty(width * height * 4, dtype=np.float32)
    image.pixels.foreach_get(data)
    return data.reshape(height, width, 4)


def _input_frames(capture, camera_name):
    """frame -> the camera's input image as Blender pixels (rows bottom-up, RGBA float), read
    by the capture reader: an image folder in its frame order, or a video."""
    from .. import _core

    # A few frames, each read once: no cache to speak of.
    reader = _core.SilhouetteExtractor(_core.open_capture(capture, trim=True), cache_bytes=0)

    def read(frame):
        bgr = reader.frame(camera_name, frame)
        rgba = np.ones(bgr.shape[:2] + (4,), dtype=np.float32)
        rgba[..., :3] = bgr[::-1, :, ::-1] / np.float32(255)
        return rgba
    return read


def _baked_frames(obj):
    """The capture frames of the scan's bake: its shape keys, or the tracks a Mesh Cache bake
    (which removes the keys) wrote one PC2 sample each for."""
    if obj is None:
        return []
    if mesh_cache.meshcap_modifier(obj) is not None:
        stored = track_store.tracks_object()
        frames = [int(f) for f in (stored or {}).get("meshcap_frames", [])]
        try:
            cached = mesh_cache.baked_local_frames(obj)
        except ValueError as error:
            raise RuntimeError(f"MeshCap: {error}") from None
        if len(cached) != len(frames):
            raise RuntimeError(f"MeshCap: '{obj.name}': the Mesh Cache file has {len(cached)} "
                               f"frames, the tracks {len(frames)} (bake again)")
        return frames
    if obj.data.shape_keys is None:
        return []
    return sorted(bake.key_frame(k.name) for k in obj.data.shape_keys.key_blocks
                  if bake.is_meshcap_key(k.name))


def render_strip(scene, path, camera_name=None, count=4, samples=8):
    settings = scene.meshcap
    obj = settings.scan
    frames = _baked_frames(obj)  # the Mesh Cache modifier plays its frames as keys would
    if not frames:
        raise RuntimeError("MeshCap: bake before rendering a preview")
    picks = [frames[int(round(i))] for i in np.linspace(0, len(frames) - 1, min(count, len(frames)))]
    cameras = [o for o in bpy.data.objects if o.type == "CAMERA" and o.get("meshcap_camera")]
    if not cameras:
        raise RuntimeError("MeshCap: import the capture before rendering a preview")
    camera = cameras[0]
    if camera_name is not None:
        camera = next((c for c in cameras if camera_name in (c.name, c["meshcap_camera"])), None)
        if camera is None:
            raise RuntimeError(f"MeshCap: no camera '{camera_name}' for the preview (the "
                               f"capture has {', '.join(c['meshcap_camera'] for c in cameras)})")
    try:
        capture = paths.capture_folder(scene)
    except paths.CaptureMissing as error:
        raise RuntimeError(f"MeshCap: {error}") from error
    scene.camera = camera
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    scene.view_settings.view_transform = "Standard"  # the inputs are plain sRGB photos
    if scene.world is None:
        scene.world = bpy.data.worlds.new("MeshCap Preview")
    scene.world.use_nodes = False
    scene.world.color = (0.8, 0.8, 0.8)
    if bpy.data.objects.get("MeshCap Preview Light") is None:
        light = bpy.data.objects.new("MeshCap Preview Light", bpy.data.lights.new(
            "MeshCap Preview Light", "SUN"))
        light.data.energy = 3.0
        light.rotation_euler = (0.6, 0.2, 0.8)
        scene.collection.objects.link(light)
    for other in bpy.data.objects:
        if other.type == "MESH" and other != obj:
            other.hide_render = True
    columns = []
    input_frame = _input_frames(capture, camera["meshcap_camera"])
    # A private folder for the renders, removed afterwards: no fixed names in the shared /tmp.
    renders = tempfile.mkdtemp(prefix="meshcap_preview_")
    output = scene.render.filepath
    try:
        for frame in picks:
            scene.frame_set(frame + settings.frame_offset)
            target = os.path.join(renders, f"{frame:04d}.png")
            scene.render.filepath = target
            bpy.ops.render.render(write_still=True)
            rendered = bpy.data.images.load(target, check_existing=False)
            bottom = _pixels(rendered)
            bpy.data.images.remove(rendered)
            top = input_frame(frame)
            columns.append(np.concatenate([bottom, top], axis=0))  # Blender rows run bottom-up
    finally:
        scene.render.filepath = output
        shutil.rmtree(renders, ignore_errors=True)
    strip = np.concatenate(columns, axis=1)
    height, width = strip.shape[:2]
    image = bpy.data.images.new("MeshCap Preview", width, height, alpha=True)
    image.pixels.foreach_set(strip.ravel())
    image.filepath_raw = path
    image.file_format = "PNG"
    os.makedirs(os.path.dirname(path), exist_ok=True)
    image.save()
    bpy.data.images.remove(image)
    return path
