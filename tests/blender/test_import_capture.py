"""Import Capture makes Blender cameras that see exactly what calibration.json describes, and
bad input is reported, not raised as a traceback."""

import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from mathutils import Vector  # noqa: E402

harness.install_addon()
import meshcap._core as core  # noqa: E402


def _blender_pixels(scene, camera_object, points):
    width, height = scene.render.resolution_x, scene.render.resolution_y
    out = np.empty((len(points), 2))
    for i, p in enumerate(points):
        ndc = world_to_camera_view(scene, camera_object, Vector(p))
        # Blender's view coordinates: 0..1 from the bottom-left image corner; SPEC pixels have
        # the top-left pixel's centre at (0, 0).
        out[i] = (ndc.x * width - 0.5, (1.0 - ndc.y) * height - 0.5)
    return out


def test_cameras_reproject_ground_truth_like_the_calibration():
    scene = bpy.context.scene
    assert bpy.ops.meshcap.import_capture(directory=harness.SAMPLE) == {"FINISHED"}
    calibration = core.read_calibration(os.path.join(harness.SAMPLE, "calibration.json"))
    vertices = np.load(os.path.join(harness.SAMPLE, "ground_truth", "vertices.npy"))
    points = vertices[0, ::7].astype(float)
    worst = 0.0
    for camera in calibration.cameras:
        obj = bpy.data.objects[camera.name]
        assert obj.type == "CAMERA"
        expected = camera.project(points)
        got = _blender_pixels(scene, obj, points)
        worst = max(worst, float(np.abs(got - expected).max()))
    print(f"MeshCap test: worst reprojection difference {worst:.2e} px")
    assert worst < 0.5, worst
    assert worst < 1e-3, worst  # the conversion is exact up to float precision


def test_scene_takes_fps_frame_range_and_resolution():
    scene = bpy.context.scene
    bpy.ops.meshcap.import_capture(directory=harness.SAMPLE)
    capture = core.open_capture(harness.SAMPLE)
    camera = capture.calibration.cameras[0]
    assert scene.render.fps / scene.render.fps_base == capture.calibration.fps
    assert (scene.frame_start, scene.frame_end) == (1, capture.frame_count)
    assert (scene.render.resolution_x, scene.render.resolution_y) == (camera.width, camera.height)
    assert len(bpy.data.collections["MeshCap Cameras"].objects) == len(capture.cameras)
    # Importing twice reuses the cameras instead of adding copies.
    bpy.ops.meshcap.import_capture(directory=harness.SAMPLE)
    assert len([o for o in bpy.data.objects if o.type == "CAMERA"
                and o.get("meshcap_camera")]) == len(capture.cameras)


def test_missing_folder_is_reported():
    missing = os.path.join(tempfile.gettempdir(), "meshcap_no_such_capture")
    error = harness.error_of(bpy.ops.meshcap.import_capture, directory=missing)
    assert "no capture folder" in error, error


def test_invalid_calibration_is_reported_with_the_field():
    folder = tempfile.mkdtemp(prefix="meshcap_badcalib_")
    os.makedirs(os.path.join(folder, "cameras", "cam00"))
    with open(os.path.join(folder, "calibration.json"), "w") as f:
        f.write('{"format": "meshcap.calibration.v1", "cameras": [{"name": "cam00", '
                '"width": 8, "height": 8, "K": [[-1, 0, 4], [0, 1, 4], [0, 0, 1]], '
                '"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 1]}]}')
    error = harness.error_of(bpy.ops.meshcap.import_capture, directory=folder)
    assert "camera 'cam00': field 'K'" in error, error


def test_import_scan_keeps_world_coordinates():
    path = os.path.join(harness.SAMPLE, "scan.obj")
    assert bpy.ops.meshcap.import_scan(filepath=path) == {"FINISHED"}
    obj = bpy.context.view_layer.objects.active
    assert bpy.context.scene.meshcap.scan == obj  # it is the Scan, whatever is active later
    vertices = np.load(os.path.join(harness.SAMPLE, "ground_truth", "vertices.npy"))[0]
    co = np.empty(len(obj.data.vertices) * 3, dtype=np.float32)
    obj.data.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3) @ np.array(obj.matrix_world)[:3, :3].T + np.array(obj.matrix_world)[:3, 3]
    assert co.shape == vertices.shape, (co.shape, vertices.shape)
    assert np.abs(co - vertices).max() < 1e-5


def test_import_scan_keeps_the_vertices_no_face_uses_in_the_files_order():
    # Blender's OBJ importer leaves vertex 2 (and 5) out: the robot's scan lost 4 of its 7214
    # that way, and every vertex after them no longer matched its ground truth and anim.pc2.
    path = os.path.join(tempfile.mkdtemp(prefix="meshcap_loose_"), "loose.obj")
    V = [(0, 0, 0), (1, 0, 0), (9, 9, 9), (0, 1, 0), (0, 0, 1), (8, 8, 8)]
    with open(path, "w") as f:
        f.write("".join(f"v {x} {y} {z}\n" for x, y, z in V))
        f.write("f 1 4 2\nf 1 2 5\nf 1 5 4\nf 2 4 5\n")
    assert bpy.ops.meshcap.import_scan(filepath=path) == {"FINISHED"}
    mesh = bpy.context.view_layer.objects.active.data
    co = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    np.testing.assert_allclose(co.reshape(-1, 3), np.array(V, float), atol=1e-6)
    faces = sorted(sorted(p.vertices) for p in mesh.polygons)
    assert faces == [[0, 1, 3], [0, 1, 4], [0, 3, 4], [1, 3, 4]], faces


def test_cameras_show_their_frames_as_background_in_step_with_the_timeline():
    assert bpy.ops.meshcap.import_capture(directory=harness.SAMPLE) == {"FINISHED"}
    capture = core.open_capture(harness.SAMPLE)
    scene = bpy.context.scene
    for source in capture.cameras:
        data = bpy.data.objects[source.name].data
        assert data.show_background_images
        assert len(data.background_images) == 1, len(data.background_images)
        background = data.background_images[0]
        assert bpy.path.abspath(background.image.filepath) == str(source.frames[0])
        assert background.image.source == "SEQUENCE"
        assert background.image_user.frame_duration == capture.frame_count
    # Capture frame f shows at scene frame offset + f (the default offset is 1).
    user = bpy.data.objects["cam05"].data.background_images[0].image_user
    for capture_frame in (0, 7, capture.frame_count - 1):
        scene.frame_set(scene.meshcap.frame_offset + capture_frame)
        assert user.frame_current == capture_frame, (capture_frame, user.frame_current)
    # A second import replaces the backgrounds instead of stacking them.
    assert bpy.ops.meshcap.import_capture(directory=harness.SAMPLE) == {"FINISHED"}
    assert len(bpy.data.objects["cam05"].data.background_images) == 1


def test_each_cameras_background_image_is_named_after_its_camera():
    # Named after their files they were 000000.jpg, 000000.jpg.001, ...: no camera could be told
    # from another in the Image editor.
    assert bpy.ops.meshcap.import_capture(directory=harness.SAMPLE) == {"FINISHED"}
    capture = core.open_capture(harness.SAMPLE)
    names = {}
    for source in capture.cameras:
        image = bpy.data.objects[source.name].data.background_images[0].image
        names[source.name] = image.name
        assert image.name == f"{source.name} frames", image.name
        assert bpy.path.abspath(image.filepath) == str(source.frames[0])
    count = len(bpy.data.images)
    # A re-import finds the same images again (by their files), names and all.
    assert bpy.ops.meshcap.import_capture(directory=harness.SAMPLE) == {"FINISHED"}
    assert len(bpy.data.images) == count
    for source in capture.cameras:
        assert bpy.data.objects[source.name].data.background_images[0].image.name == \
            names[source.name]
    # A capture elsewhere replaces the camera's image, and the new one takes the name.
    import shutil
    folder = os.path.join(tempfile.mkdtemp(prefix="meshcap_names_"), "capture")
    shutil.copytree(harness.SAMPLE, folder, ignore=shutil.ignore_patterns("ground_truth"))
    assert bpy.ops.meshcap.import_capture(directory=folder) == {"FINISHED"}
    image = bpy.data.objects["cam00"].data.background_images[0].image
    assert image.name == "cam00 frames", image.name
    assert bpy.path.abspath(image.filepath).startswith(folder), image.filepath
    assert not any(i.name.startswith("cam00 frames.") for i in bpy.data.images)
    # The names are kept in the .blend, and the frames still play from it.
    path = os.path.join(os.path.dirname(folder), "named.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    background = bpy.data.objects["cam05"].data.background_images[0]
    assert background.image.name == "cam05 frames" and background.image.source == "SEQUENCE"
    scene.frame_set(scene.meshcap.frame_offset + 7)
    assert background.image_user.frame_current == 7, background.image_user.frame_current


def test_the_backgrounds_and_the_range_follow_a_changed_frame_offset():
    scene = bpy.context.scene
    scene.meshcap.frame_offset = 1
    assert bpy.ops.meshcap.import_capture(directory=harness.SAMPLE) == {"FINISHED"}
    frames = scene.meshcap.capture_frames
    scene.meshcap.frame_offset = 101
    assert (scene.frame_start, scene.frame_end) == (101, 100 + frames)
    for name in ("cam00", "cam05"):
        user = bpy.data.objects[name].data.background_images[0].image_user
        for capture_frame in (0, 7, frames - 1):
            scene.frame_set(101 + capture_frame)
            assert user.frame_current == capture_frame, (name, capture_frame, user.frame_current)
    # A range the artist set is left alone; the backgrounds still follow.
    scene.frame_start, scene.frame_end = 105, 110
    scene.meshcap.frame_offset = 1
    assert (scene.frame_start, scene.frame_end) == (105, 110)
    user = bpy.data.objects["cam05"].data.background_images[0].image_user
    scene.frame_set(1 + 7)
    assert user.frame_current == 7, user.frame_current


def test_uneven_cameras_are_rejected_or_trimmed_with_trim_cameras():
    import json
    import shutil

    folder = tempfile.mkdtemp(prefix="meshcap_uneven_")
    with open(os.path.join(harness.SAMPLE, "calibration.json")) as f:
        calibration = json.load(f)
    calibration["cameras"] = calibration["cameras"][:2]
    with open(os.path.join(folder, "calibration.json"), "w") as f:
        json.dump(calibration, f)
    for index, camera in enumerate(calibration["cameras"]):
        os.makedirs(os.path.join(folder, "cameras", camera["name"]))
        for frame in range(4 - index):  # 4 and 3 frames
            shutil.copy(os.path.join(harness.SAMPLE, "cameras", camera["name"],
                                     f"{frame:06d}.jpg"),
                        os.path.join(folder, "cameras", camera["name"]))
    settings = bpy.context.scene.meshcap
    settings.trim = False
    error = harness.error_of(bpy.ops.meshcap.import_capture, directory=folder)
    assert "different frame counts" in error and "Trim Cameras" in error, error
    settings.trim = True
    assert bpy.ops.meshcap.import_capture(directory=folder) == {"FINISHED"}
    assert settings.capture_frames == 3
    # Tracking is asked to trim too (the later steps always do: they work on tracked frames);
    # End 0 is the capture's end.
    settings.use_frame_range, settings.frame_begin, settings.frame_end = True, 1, 0
    assert settings.track_options()["trim"] and settings.pipeline_options()["trim"]
    settings.trim = False
    assert not settings.track_options()["trim"] and settings.pipeline_options()["trim"]
    assert settings.track_options()["frames"] == settings.pipeline_options()["frame_range"] == (
        1, -1)
    settings.trim, settings.use_frame_range = False, False


def test_check_images_lists_each_unusable_frame():
    """Check Images decodes the whole capture up front: a truncated frame 17 of cam03 is named
    with its file, camera and frame, where Import Capture (which reads frame 0) accepts it."""
    import shutil
    folder = os.path.join(tempfile.mkdtemp(prefix="meshcap_check_"), "capture")
    shutil.copytree(harness.SAMPLE, folder, ignore=shutil.ignore_patterns("ground_truth"))
    settings = bpy.context.scene.meshcap
    assert bpy.ops.meshcap.import_capture(directory=folder) == {"FINISHED"}
    assert bpy.ops.meshcap.check_capture() == {"FINISHED"}
    assert settings.status.startswith("MeshCap: every image decodes"), settings.status
    cut = os.path.join(folder, "cameras", "cam03", "000017.jpg")
    with open(cut, "rb") as f:
        head = f.read(3000)
    with open(cut, "wb") as f:
        f.write(head)
    assert bpy.ops.meshcap.import_capture(directory=folder) == {"FINISHED"}
    error = harness.error_of(bpy.ops.meshcap.check_capture)
    assert "1 unusable image" in error, error
    assert f"{cut}: camera 'cam03': frame 17: truncated JPEG" in settings.status, settings.status



def test_check_images_sums_up_a_camera_of_resized_frames_with_a_frame_s_advice():
    """cam00's frames and plate at half size: counted per camera, and the summary quotes a
    frame's problem (with the resize advice), not the plate's."""
    import shutil
    import subprocess
    from meshcap.blender import pipeline_ops
    folder = os.path.join(tempfile.mkdtemp(prefix="meshcap_check_half_"), "capture")
    shutil.copytree(harness.SAMPLE, folder, ignore=shutil.ignore_patterns("ground_truth"))
    settings = bpy.context.scene.meshcap
    assert bpy.ops.meshcap.import_capture(directory=folder) == {"FINISHED"}
    cam00 = os.path.join(folder, "cameras", "cam00")
    plate = os.path.join(folder, "backgrounds", "cam00.png")
    half = os.path.join(os.path.dirname(folder), "half")
    os.makedirs(half)
    for source, target in ((os.path.join(cam00, "%06d.jpg"), os.path.join(half, "%06d.jpg")),
                           (plate, os.path.join(half, "plate.png"))):
        subprocess.run(["ffmpeg", "-v", "error", "-i", source, "-vf", "scale=160:160", "-q:v",
                        "2", "-start_number", "0", target], check=True)
    shutil.move(os.path.join(half, "plate.png"), plate)
    for name in os.listdir(half):
        shutil.move(os.path.join(half, name), os.path.join(cam00, name))
    error = harness.error_of(bpy.ops.meshcap.check_capture)
    assert "25 unusable images in 1 camera" in error, error
    assert settings.status.startswith(
        f"MeshCap: 25 unusable images in 1 camera, e.g. {cam00}/000000.jpg: camera 'cam00': "
        "frame 0 is 160x160 but calibration.json says 320x320; the aspect ratio is the same"), \
        settings.status
    assert pipeline_ops._camera_named(f"{plate}: camera 'cam00': background plate") == "cam00"
    assert pipeline_ops._camera_named("calibration.json: no camera") == ""



def test_convert_calibration_fits_resized_frames_and_keeps_the_file_it_replaces():
    """Every camera at half size: Import Capture names Convert Calibration; with Fit to Frames
    it rewrites calibration.json (the old one kept beside it) and imports the capture again."""
    import json
    import shutil
    import subprocess
    folder = os.path.join(tempfile.mkdtemp(prefix="meshcap_convert_"), "capture")
    os.makedirs(os.path.join(folder, "backgrounds"))
    calibration = os.path.join(folder, "calibration.json")
    shutil.copy(os.path.join(harness.SAMPLE, "calibration.json"), calibration)
    for c in range(8):
        camera = f"cam{c:02d}"
        os.makedirs(os.path.join(folder, "cameras", camera))
        for source, target in (
                (os.path.join(harness.SAMPLE, "cameras", camera, "%06d.jpg"),
                 os.path.join(folder, "cameras", camera, "%06d.png")),
                (os.path.join(harness.SAMPLE, "backgrounds", f"{camera}.png"),
                 os.path.join(folder, "backgrounds", f"{camera}.png"))):
            subprocess.run(["ffmpeg", "-v", "error", "-i", source, "-frames:v", "2", "-vf",
                            "scale=160:160", "-start_number", "0", target], check=True)
    bpy.ops.wm.read_homefile(use_empty=True)
    settings = bpy.context.scene.meshcap
    error = harness.error_of(bpy.ops.meshcap.import_capture, directory=folder)
    assert "frame 0 is 160x160 but calibration.json says 320x320" in error, error
    assert "Convert Calibration (Capture panel) with Fit to Frames rescales each " \
        "camera's intrinsics to its frames" in error, error
    assert "meshcap calib convert" not in error, error
    original = open(calibration, "rb").read()
    assert bpy.ops.meshcap.convert_calibration(filepath=calibration,
                                               fit_frames=True) == {"FINISHED"}
    assert open(calibration + ".bak", "rb").read() == original
    before = json.loads(original)["cameras"][3]["K"]
    after = json.load(open(calibration))["cameras"][3]["K"]
    assert abs(after[0][0] - before[0][0] / 2) < 1e-9, (before, after)
    assert abs(after[1][2] - ((before[1][2] + 0.5) / 2 - 0.5)) < 1e-9, (before, after)
    # Imported again: the cameras and the render size follow.
    assert os.path.samefile(bpy.path.abspath(settings.capture_dir), folder)
    assert settings.capture_frames == 2 and settings.capture_cameras == 8
    assert bpy.context.scene.render.resolution_x == 160
    # A second conversion keeps the first's file too.
    assert bpy.ops.meshcap.convert_calibration(filepath=calibration,
                                               resize=(160, 160)) == {"FINISHED"}
    assert os.path.isfile(calibration + ".001.bak")
    # A wrong size: written, and the import that follows says why it refuses the capture.
    error = harness.error_of(bpy.ops.meshcap.convert_calibration, filepath=calibration,
                             resize=(80, 80))
    assert "frame 0 is 160x160 but calibration.json says 80x80" in error, error
    assert bpy.ops.meshcap.convert_calibration(filepath=calibration,
                                               fit_frames=True) == {"FINISHED"}
    # Another capture's calibration.json is written beside it, whatever the scene's capture.
    elsewhere = os.path.join(os.path.dirname(folder), "elsewhere")
    os.makedirs(elsewhere)
    shutil.copy(os.path.join(harness.SAMPLE, "calibration.json"), elsewhere)
    mine = open(calibration, "rb").read()
    assert bpy.ops.meshcap.convert_calibration(
        filepath=os.path.join(elsewhere, "calibration.json"), resize=(160, 160)) == {"FINISHED"}
    assert open(calibration, "rb").read() == mine, "the scene's capture was rewritten"
    assert json.load(open(os.path.join(elsewhere, "calibration.json")))["cameras"][0]["width"] == 160
    # A Pose2Sim .toml into a folder that is no capture: written there, nothing imported.
    settings.capture_dir = ""
    other = os.path.join(os.path.dirname(folder), "pose2sim")
    os.makedirs(other)
    toml = os.path.join(other, "calib.toml")
    shutil.copy(os.path.join(harness.SOURCE_DIR, "tests", "data", "calibration", "pose2sim.toml"),
                toml)
    assert bpy.ops.meshcap.convert_calibration(filepath=toml, scale=0.001) == {"FINISHED"}
    written = json.load(open(os.path.join(other, "calibration.json")))
    assert [c["name"] for c in written["cameras"]] == ["cam_01", "cam_02"]
    assert abs(written["cameras"][1]["t"][2] - 0.004) < 1e-9  # Blender's float32 0.001
    assert not settings.capture_dir


harness.run(dict(globals()))
