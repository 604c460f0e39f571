"""Operators: each validates its input, calls the core, and reports errors in Blender's report
area instead of raising."""

import os
import shutil

import bpy
from bpy.props import BoolProperty, FloatProperty, IntVectorProperty, StringProperty
from mathutils import Matrix

from ..core import blender_camera
from ..core.text import count, in_blender_terms
from . import paths, track_store

CAMERA_COLLECTION = "MeshCap Cameras"
_TRIED = {"folder": ""}  # the capture folder whose import failed last, this session


def _native():
    """The compiled core, imported on first use so that registering never fails on it."""
    from .. import _core

    return _core


def ensure_collection(scene, name):
    """The collection `name`, created and linked to the scene when missing."""
    collection = bpy.data.collections.get(name)
    if collection is None:
        collection = bpy.data.collections.new(name)
    if collection.name not in scene.collection.children:
        scene.collection.children.link(collection)
    return collection


def create_camera(scene, collection, camera):
    """One Blender camera whose view matches a calibrated camera (undistorted)."""
    settings = blender_camera.intrinsics_to_blender(camera.K, camera.width, camera.height)
    data = bpy.data.cameras.get(camera.name) or bpy.data.cameras.new(camera.name)
    data.lens_unit = "MILLIMETERS"
    data.lens = settings["lens"]
    data.sensor_width = settings["sensor_width"]
    data.sensor_height = settings["sensor_height"]
    data.sensor_fit = settings["sensor_fit"]
    data.shift_x = settings["shift_x"]
    data.shift_y = settings["shift_y"]
    data.clip_start = 0.05
    data.clip_end = 200.0
    obj = bpy.data.objects.get(camera.name)
    if obj is None or obj.type != "CAMERA":
        obj = bpy.data.objects.new(camera.name, data)
    obj.data = data
    if obj.name not in collection.objects:
        collection.objects.link(obj)
    obj.matrix_world = Matrix(blender_camera.pose_to_blender(camera.R, camera.t).tolist())
    obj["meshcap_camera"] = camera.name
    return obj, settings


def attach_background(camera_object, source, frame_count, scene_start):
    """The camera's frames (image sequence) or video as its background image, so the artist can
    look through the camera at the capture; capture frame f shows at scene frame scene_start + f.
    Returns the image, or None when the camera has no frames to show."""
    data = camera_object.data
    is_video = source.kind == _native().FrameSourceKind.VIDEO
    path = str(source.video) if is_video else (str(source.frames[0]) if source.frames else "")
    if not path:
        return None
    previous = {b.image for b in data.background_images if b.image is not None}
    data.background_images.clear()  # MeshCap's own cameras: a re-import replaces them
    image = bpy.data.images.load(path, check_existing=True)  # a re-import finds it by its file
    # Named after the file, every camera's image was '000000.jpg' (.001, ...) in the editors.
    name = f"{camera_object.get('meshcap_camera', camera_object.name)} "
    name += "video" if is_video else "frames"
    # An earlier import's image of other files holds the name: gone unless something else
    # (a compositor node) uses it. Its user count is not lowered by clear(); the map is right.
    stale = [old for old in previous if old != image
             and (old.name == name or old.name.startswith(name + "."))]
    for old, users in bpy.data.user_map(subset=stale).items() if stale else ():
        if not users and not old.use_fake_user:
            bpy.data.images.remove(old)
    image.name = name
    background = data.background_images.new()
    background.image = image
    background.frame_method = "FIT"
    background.alpha = 1.0
    user = background.image_user
    user.frame_duration = frame_count
    user.use_auto_refresh = True
    if is_video:
        image.source = "MOVIE"
        user.frame_start, user.frame_offset = scene_start, 0
    else:
        mapping = blender_camera.sequence_frame_offset(path, scene_start)
        if mapping is not None and frame_count > 1:
            image.source = "SEQUENCE"
            user.frame_start, user.frame_offset = mapping["frame_start"], mapping["frame_offset"]
    data.show_background_images = True
    data["meshcap_frame_offset"] = scene_start  # follow_frame_offset shifts from here
    return image


def follow_frame_offset(scene):
    """After Frame Offset changed: MeshCap's camera backgrounds, the tracks, the handles' keys
    (and the scene's range, when it is still the imported capture's) move with it, so capture
    frame i stays at offset + i. A bake is not moved: Bake again (Correct refuses a bake of
    another offset)."""
    offset = scene.meshcap.frame_offset
    for obj in scene.objects:
        data = obj.data if obj.type == "CAMERA" and "meshcap_camera" in obj else None
        if data is None or "meshcap_frame_offset" not in data:
            continue
        delta = offset - int(data["meshcap_frame_offset"])
        if delta == 0:
            continue
        for background in data.background_images:
            background.image_user.frame_start += delta
        data["meshcap_frame_offset"] = offset
    previous = scene.meshcap.get("imported_offset")  # set by Import Capture
    track_store.follow_frame_offset(scene, offset if previous is None else previous)
    from . import handles  # handles imports this module

    handles.follow_frame_offset(scene, offset if previous is None else previous)
    if previous is None:
        return
    frames = scene.meshcap.capture_frames
    if frames > 0 and (scene.frame_start, scene.frame_end) == (previous, previous + frames - 1):
        scene.frame_start, scene.frame_end = offset, offset + frames - 1
    scene.meshcap["imported_offset"] = offset


def import_capture(scene, folder, report):
    """Import Capture's work on an existing folder; False (reported) when it is refused."""
    try:
        capture = _native().open_capture(folder, trim=scene.meshcap.trim)
    except (ValueError, RuntimeError) as error:
        _TRIED["folder"] = folder  # where Convert Calibration, its likely fix, opens
        report({"ERROR"}, f"MeshCap: {in_blender_terms(error)}")
        return False
    for warning in capture.warnings:
        report({"WARNING"}, f"MeshCap: {warning}")

    collection = ensure_collection(scene, CAMERA_COLLECTION)
    first = None
    offset = scene.meshcap.frame_offset
    sources = {source.name: source for source in capture.cameras}
    for camera in capture.calibration.cameras:
        obj, settings = create_camera(scene, collection, camera)
        if camera.name in sources:
            attach_background(obj, sources[camera.name], capture.frame_count, offset)
        if settings["focal_mismatch"] > 0.005:
            report({"WARNING"}, f"MeshCap: camera '{camera.name}': fx and fy differ by "
               f"{100 * settings['focal_mismatch']:.1f}%, Blender uses fx")
        first = first or (obj, settings)
    obj, settings = first
    scene.camera = obj
    scene.render.resolution_x = settings["resolution_x"]
    scene.render.resolution_y = settings["resolution_y"]
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    fps = capture.calibration.fps
    scene.render.fps = max(1, round(fps))
    scene.render.fps_base = scene.render.fps / fps
    scene.frame_start = offset
    scene.frame_end = offset + capture.frame_count - 1
    scene.meshcap["imported_offset"] = offset

    _TRIED["folder"] = ""
    scene.meshcap.capture_dir = folder
    paths.remember_capture(scene)  # its place relative to the .blend, for a later move
    scene.meshcap.capture_cameras = len(capture.cameras)
    scene.meshcap.capture_frames = capture.frame_count
    report({"INFO"}, f"MeshCap: {count(len(capture.cameras), 'camera')}, "
           f"{count(capture.frame_count, 'frame')} at {fps:g} fps")
    return True


class MESHCAP_OT_import_capture(bpy.types.Operator):
    """Read a capture folder: one Blender camera per calibrated camera, scene fps, frame range
    and render resolution"""

    bl_idname = "meshcap.import_capture"
    bl_label = "Import Capture"
    bl_options = {"REGISTER", "UNDO"}

    directory: StringProperty(name="Capture Folder", subtype="DIR_PATH")

    def invoke(self, context, event):
        if not self.directory:
            try:  # the browser opens where the capture is now, moved or not
                self.directory = paths.find_capture(context.scene)[0]
            except paths.CaptureMissing:
                self.directory = context.scene.meshcap.capture_dir
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        scene = context.scene
        if self.directory:
            folder = bpy.path.abspath(self.directory)
            if not os.path.isdir(folder):
                self.report({"ERROR"}, f"MeshCap: no capture folder at '{folder}'")
                return {"CANCELLED"}
        else:  # the scene's capture again, found where it is now
            folder = paths.capture_or_report(scene, self)
            if folder is None:
                return {"CANCELLED"}
        return {"FINISHED"} if import_capture(scene, folder, self.report) else {"CANCELLED"}


class MESHCAP_OT_import_scan(bpy.types.Operator):
    """Import the subject's static scan (OBJ or PLY) without axis conversion: MeshCap's world is
    Z-up like Blender's"""

    bl_idname = "meshcap.import_scan"
    bl_label = "Import Scan"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(name="Scan", subtype="FILE_PATH")
    filter_glob: StringProperty(default="*.obj;*.ply", options={"HIDDEN"})

    def invoke(self, context, event):
        try:
            capture = paths.capture_folder(context.scene, self.report)
        except paths.CaptureMissing:
            capture = ""  # the browser opens where it is
        for name in ("scan.obj", "scan.ply"):
            if capture and os.path.isfile(os.path.join(capture, name)):
                self.filepath = os.path.join(capture, name)
                break
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        path = bpy.path.abspath(self.filepath)
        if not os.path.isfile(path):
            self.report({"ERROR"}, f"MeshCap: no scan file at '{path}'")
            return {"CANCELLED"}
        extension = os.path.splitext(path)[1].lower()
        before = set(bpy.data.objects)
        try:
            if extension == ".obj":
                bpy.ops.wm.obj_import(filepath=path, forward_axis="Y", up_axis="Z")
            elif extension == ".ply":
                bpy.ops.import_mesh.ply(filepath=path)
            else:
                self.report({"ERROR"}, f"MeshCap: '{path}': scans must be .obj or .ply")
                return {"CANCELLED"}
        except RuntimeError as error:
            self.report({"ERROR"}, f"MeshCap: cannot import '{path}': {error}")
            return {"CANCELLED"}
        meshes = [o for o in set(bpy.data.objects) - before if o.type == "MESH"]
        if not meshes:
            self.report({"ERROR"}, f"MeshCap: '{path}' contains no mesh")
            return {"CANCELLED"}
        restored = _restore_loose_vertices(meshes[0], path) if len(meshes) == 1 else 0
        if restored is None:
            self.report({"WARNING"}, f"MeshCap: Blender's importer left out vertices of '{path}' "
                        "that no face uses, and they could not be put back: the vertex order "
                        "differs from the file's, so `meshcap run` outputs and ground truth made "
                        "for the file do not match this mesh")
        for obj in meshes:
            obj["meshcap_scan"] = path
        context.view_layer.objects.active = meshes[0]
        context.scene.meshcap.scan = meshes[0]
        kept = f", {restored} of them used by no face, kept in the file's order" if restored else ""
        self.report({"INFO"}, f"MeshCap: imported {meshes[0].name} "
                    f"({count(len(meshes[0].data.vertices), 'vertex', 'vertices')}{kept})")
        return {"FINISHED"}


def _restore_loose_vertices(obj, path):
    """Puts back, in the file's order, the vertices that Blender's OBJ importer leaves out (those
    no face uses): meshcap run's anim.pc2 and a capture's ground truth count them, so without
    them every later vertex would be another. Returns how many (0: none was missing), or None
    when the imported mesh is not the file's used vertices in order."""
    import bmesh
    import numpy as np

    mesh = obj.data
    read = _native().read_mesh(path)
    V, F = np.asarray(read["V"]), np.asarray(read["F"])
    if len(mesh.vertices) >= len(V):
        return 0
    used = np.unique(F)
    co = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    if len(used) != len(mesh.vertices) or not np.allclose(co.reshape(-1, 3), V[used], atol=1e-5):
        return None
    bm = bmesh.new()
    bm.from_mesh(mesh)
    bm.verts.ensure_lookup_table()
    order = {v: int(i) for v, i in zip(bm.verts, used)}
    for i in np.setdiff1d(np.arange(len(V)), used):
        order[bm.verts.new(V[i])] = int(i)
    bm.verts.sort(key=lambda v: order[v])
    bm.to_mesh(mesh)
    bm.free()
    mesh.update()
    return len(V) - len(used)


class MESHCAP_OT_convert_calibration(bpy.types.Operator):
    """Write the capture folder's calibration.json from a Pose2Sim/Anipose .toml or EasyMocap
    intri.yml + extri.yml, or rescale a calibration.json to resized frames; the file it
    replaces is kept beside it, and the capture is imported again"""

    bl_idname = "meshcap.convert_calibration"
    bl_label = "Convert Calibration"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(name="Calibration", subtype="FILE_PATH",
                             description="calibration.json, a .toml, intri.yml or extri.yml")
    filter_glob: StringProperty(default="*.json;*.toml;*.yml;*.yaml", options={"HIDDEN"})
    fit_frames: BoolProperty(
        name="Fit to Frames", default=False,
        description="Rescale each camera whose frames in the capture folder are of another size "
                    "(resized after calibrating) to them; the others stay")
    resize: IntVectorProperty(
        name="Resize", size=2, default=(0, 0), min=0,
        description="Frames resized after calibrating: rescale every camera's intrinsics to "
                    "this width and height in pixels (0 = keep)")
    fps: FloatProperty(name="FPS", default=25.0, min=0.001,
                       description="Frames per second to record (.toml and EasyMocap files do "
                                   "not store it)")
    scale: FloatProperty(name="Scale", default=1.0, min=1e-9, precision=4,
                         description="Multiplies translations, e.g. 0.001 for millimetres")
    size: IntVectorProperty(
        name="Image Size", size=2, default=(0, 0), min=0,
        description="EasyMocap files that do not store the image size: width and height in "
                    "pixels (0 = read it from the images beside them)")

    def invoke(self, context, event):
        folder = _TRIED["folder"] or self._capture(context)  # a failed import: likely its fix
        if not self.filepath and folder:
            self.filepath = os.path.join(folder, "calibration.json")
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def draw(self, context):
        layout = self.layout
        layout.label(text="Frames resized after calibrating:")
        layout.prop(self, "fit_frames")
        row = layout.row(align=True)
        row.active = not self.fit_frames
        row.label(text="Resize all (W, H)")
        row.prop(self, "resize", text="")
        layout.label(text="Converting a .toml or EasyMocap file:")
        layout.prop(self, "fps")
        layout.prop(self, "scale")  # of translations: "Translation Scale" was cut
        row = layout.row(align=True)
        row.label(text="Image Size (W, H)")
        row.prop(self, "size", text="")

    @staticmethod
    def _capture(context):
        folder = bpy.path.abspath(context.scene.meshcap.capture_dir)
        return folder if folder and os.path.isdir(folder) else ""

    def _target(self, context, source):
        """The folder whose calibration.json is written: the source's own capture (a folder,
        a calibration.json, a file beside cameras/), else the scene's, else the source's."""
        beside = source if os.path.isdir(source) else os.path.dirname(source)
        if os.path.isdir(source) or os.path.basename(source) == "calibration.json" or \
                os.path.isdir(os.path.join(beside, "cameras")):
            return beside
        return self._capture(context) or beside

    def execute(self, context):
        source = bpy.path.abspath(self.filepath)
        if not os.path.exists(source):
            self.report({"ERROR"}, f"MeshCap: no calibration at '{source}'")
            return {"CANCELLED"}
        folder = self._target(context, source)
        target = os.path.join(folder, "calibration.json")
        try:
            calibration = _native().read_calibration_any(
                source, fps=self.fps, scale=self.scale, size=tuple(self.size),
                resize=(0, 0) if self.fit_frames else tuple(self.resize),
                fit_frames=folder if self.fit_frames else "")
        except (ValueError, RuntimeError) as error:
            self.report({"ERROR"}, f"MeshCap: {error}")
            return {"CANCELLED"}
        for warning in calibration.warnings:
            self.report({"WARNING"}, f"MeshCap: {warning}")
        kept = ""
        try:
            if os.path.exists(target):  # nothing lost: the file it replaces stays beside it
                backup = paths.first_free(target + ".bak", target + ".bak")[1]
                shutil.copy2(target, backup)
                kept = f"; the previous one is kept as {os.path.basename(backup)}"
            _native().write_calibration(calibration, target)  # whole or not at all
        except (OSError, ValueError, RuntimeError) as error:
            self.report({"ERROR"}, f"MeshCap: cannot write {target}: {error}")
            return {"CANCELLED"}
        cameras = ", ".join(f"{c.name} {c.width}x{c.height}" for c in calibration.cameras)
        self.report({"INFO"}, f"MeshCap: wrote {target}: "
                    f"{count(len(calibration.cameras), 'camera')} ({cameras}){kept}")
        if os.path.isdir(os.path.join(folder, "cameras")):  # a capture: its cameras follow
            import_capture(context.scene, folder, self.report)
        return {"FINISHED"}


CLASSES = (MESHCAP_OT_import_capture, MESHCAP_OT_import_scan, MESHCAP_OT_convert_calibration)
