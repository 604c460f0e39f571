"""The headless batch, run as the README runs it (a child Blender without --python-exit-code):
bad input exits 2 and a failed computation 1, each with one line on stderr and no traceback; a
failure leaves a previous OUT.blend as it was; a good run writes OUT.blend and the preview and
leaves no renders in the temporary folder."""

import os
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_addon()  # into this test's profile, which the child Blenders share

WORK = tempfile.mkdtemp(prefix="meshcap_batch_")
CACHE = os.path.join(WORK, "cache")  # shared: the runs after the first resume from it
PREVIOUS = b"a previous OUT.blend\n"


# A preview render that fails (a full disk, say), for a failure after the bake: a bad
# --preview path is refused before any work.
FAILING_PREVIEW = ("import meshcap.blender.preview as p\n"
                   "def fail(*args, **kwargs): raise OSError(28, 'No space left on device')\n"
                   "p.render_strip = fail\n")


def _batch(*args, script=False, env=None, prelude=""):
    """Runs the batch in a child Blender; (status, stdout, stderr)."""
    if script:  # scripts/blender_batch.py, installing the built zip
        command = [bpy.app.binary_path, "-b", "--factory-startup", "--python",
                   os.path.join(harness.SOURCE_DIR, "scripts", "blender_batch.py"), "--",
                   "--install", os.environ["MESHCAP_ADDON_ZIP"], *args]
    else:
        command = [bpy.app.binary_path, "-b", "--factory-startup", "--addons", "meshcap",
                   "--python-expr", prelude + "import meshcap.batch; meshcap.batch.main()", "--",
                   *args]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600,
                          env=dict(os.environ, **(env or {})))
    return done.returncode, done.stdout, done.stderr


def _previous_out(name):
    folder = os.path.join(WORK, name)
    os.makedirs(folder, exist_ok=True)
    out = os.path.join(folder, "out.blend")
    with open(out, "wb") as f:
        f.write(PREVIOUS)
    return folder, out


def _blocker(path):
    """A file where a folder is needed: nothing can be made inside it."""
    with open(path, "w") as f:
        f.write("not a folder\n")
    return path


def _assert_one_line(stderr, status, *words):
    lines = [line for line in stderr.splitlines() if line.startswith("meshcap:")]
    assert len(lines) == 1, stderr
    expected = "meshcap: error: " if status == 2 else "meshcap: failed: "
    assert lines[0].startswith(expected), lines
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert "Traceback" not in stderr, stderr


def _assert_untouched(folder, out):
    with open(out, "rb") as f:
        assert f.read() == PREVIOUS, "a failed batch overwrote OUT.blend"
    leftovers = [n for n in os.listdir(folder) if "partial" in n]
    assert not leftovers, leftovers


def test_a_truncated_jpeg_exits_2_and_keeps_the_previous_blend():
    capture = os.path.join(WORK, "truncated")
    shutil.copytree(harness.SAMPLE, capture)
    image = os.path.join(capture, "cameras", "cam02", "000002.jpg")
    with open(image, "rb") as f:
        data = f.read()
    with open(image, "wb") as f:
        f.write(data[:len(data) // 2])
    folder, out = _previous_out("truncated_out")
    for script in (False, True):
        status, _, stderr = _batch("--capture", capture, "--save", out, "--frames", "0:4",
                                   "--cache", os.path.join(WORK, "cache_truncated"),
                                   script=script)
        assert status == 2, (status, stderr)
        _assert_one_line(stderr, 2, "cam02", "frame 2", "truncated JPEG")
        _assert_untouched(folder, out)


def test_bad_frames_exit_2_with_the_argument_named():
    folder, out = _previous_out("frames_out")
    for frames, words in (("5", ("--frames '5'", "a:b")), ("x:3", ("--frames 'x:3'",)),
                          ("4:2", ("--frames '4:2'",))):
        status, _, stderr = _batch("--capture", harness.SAMPLE, "--save", out,
                                   "--frames", frames)
        assert status == 2, (frames, status, stderr)
        _assert_one_line(stderr, 2, *words)
        _assert_untouched(folder, out)
    # A range past the capture's end is refused as Track refuses it.
    status, _, stderr = _batch("--capture", harness.SAMPLE, "--save", out, "--frames", "20:50",
                               "--cache", CACHE)
    assert status == 2, (status, stderr)
    _assert_one_line(stderr, 2, "frame range 20:50", "0:24")
    _assert_untouched(folder, out)


def test_a_bad_preview_exits_2_before_any_work():
    folder, out = _previous_out("preview_out")
    blocker = _blocker(os.path.join(folder, "a_file"))
    for extra, words in ((("--preview", os.path.join(folder, "p.png"), "--preview-camera",
                           "cam99"), ("--preview-camera 'cam99'", "cam00, cam01")),
                         (("--preview", os.path.join(blocker, "p.png")),
                          ("--preview", "cannot create the folder")),
                         (("--preview", folder), ("is a folder",)),
                         (("--preview", os.path.join(folder, "p.png"), "--preview-frames", "0"),
                          ("--preview-frames 0",))):
        status, stdout, stderr = _batch("--capture", harness.SAMPLE, "--save", out, *extra)
        assert status == 2, (extra, status, stderr)
        _assert_one_line(stderr, 2, *words)
        assert "trajectories" not in stdout  # refused before Track
        _assert_untouched(folder, out)


def test_a_missing_capture_exits_2():
    folder, out = _previous_out("missing_out")
    status, _, stderr = _batch("--capture", os.path.join(WORK, "nowhere"), "--save", out)
    assert status == 2, (status, stderr)
    _assert_one_line(stderr, 2, "nowhere")
    _assert_untouched(folder, out)


def test_a_failed_bake_exits_1():
    folder, out = _previous_out("failed_out")
    blocker = _blocker(os.path.join(WORK, "a_file"))
    status, _, stderr = _batch("--capture", harness.SAMPLE, "--save", out, "--frames", "0:3",
                               "--cache", CACHE, "--mesh-cache",
                               os.path.join(blocker, "anim.pc2"))
    assert status == 1, (status, stderr)
    _assert_one_line(stderr, 1, "cannot bake")
    _assert_untouched(folder, out)


def test_a_good_run_writes_the_blend_and_the_preview_and_no_renders_in_tmp():
    folder, out = _previous_out("good_out")
    private_tmp = os.path.join(WORK, "tmp")
    os.makedirs(private_tmp)
    strip = os.path.join(folder, "preview.png")
    status, stdout, stderr = _batch("--capture", harness.SAMPLE, "--save", out, "--frames",
                                    "0:3", "--cache", CACHE, "--preview", strip,
                                    "--preview-frames", "2", script=True,
                                    env={"TMPDIR": private_tmp})
    assert status == 0, (status, stdout[-2000:], stderr)
    with open(out, "rb") as f:
        assert f.read(7) == b"BLENDER", "OUT.blend is not the batch's .blend"
    assert os.path.getsize(strip) > 0
    assert not [n for n in os.listdir(folder) if "partial" in n], os.listdir(folder)
    left = [os.path.join(root, n) for root, dirs, files in os.walk(private_tmp)
            for n in dirs + files if "meshcap_preview" in n]
    assert not left, left
    # The saved file is the baked scene (its keys play from Frame Offset), not the preview's.
    bpy.ops.wm.open_mainfile(filepath=out)
    scene = bpy.context.scene
    assert scene.meshcap.baked_frames == 3
    assert bpy.data.objects.get("MeshCap Preview Light") is None


def _pixels(path):
    """An image file as Blender loads it: H x W x 4 floats, rows bottom-up."""
    image = bpy.data.images.load(path, check_existing=False)
    width, height = image.size
    pixels = np.empty(width * height * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    bpy.data.images.remove(image)
    return pixels.reshape(height, width, 4)


def _strip_row(path, columns, inputs=False):
    """The strip's bottom row (the renders; Blender rows run bottom-up) or its top row (the
    input frames), one array a column."""
    pixels = _pixels(path)
    half = pixels.shape[0] // 2
    pixels = pixels[half:] if inputs else pixels[:half]
    return np.split(pixels[:, :, :3], columns, axis=1)


def _video_capture(frames):
    """The sample with each camera's first `frames` frames as a lossless RGB video."""
    root = os.path.join(WORK, "video_capture")
    shutil.copytree(harness.SAMPLE, root, ignore=shutil.ignore_patterns("ground_truth"))
    cameras = os.path.join(root, "cameras")
    for name in sorted(os.listdir(cameras)):
        folder = os.path.join(cameras, name)
        subprocess.run(["ffmpeg", "-v", "error", "-y", "-framerate", "25", "-i",
                        os.path.join(folder, "%06d.jpg"), "-frames:v", str(frames), "-c:v",
                        "ffv1", "-pix_fmt", "bgr0", folder + ".mkv"], check=True)
        shutil.rmtree(folder)
    return root


def test_a_capture_of_videos_previews_its_input_frames():
    # The preview read input frames from image folders only, and refused a capture of videos.
    capture = _video_capture(3)
    folder, out = _previous_out("video_out")
    strip = os.path.join(folder, "preview.png")
    status, stdout, stderr = _batch("--capture", capture, "--save", out, "--frames", "0:3",
                                    "--preview", strip, "--preview-camera", "cam02",
                                    "--preview-frames", "2")
    assert status == 0, (status, stdout[-2000:], stderr)
    tops = _strip_row(strip, 2, inputs=True)
    # Against ffmpeg's own decode of the video (lossless, so the two decoders agree exactly).
    decoded = os.path.join(WORK, "video_frames")
    os.makedirs(decoded, exist_ok=True)
    subprocess.run(["ffmpeg", "-v", "error", "-i", os.path.join(capture, "cameras", "cam02.mkv"),
                    "-start_number", "0", os.path.join(decoded, "%06d.png")], check=True)
    for top, frame in zip(tops, (0, 2)):
        expected = _pixels(os.path.join(decoded, f"{frame:06d}.png"))[:, :, :3]
        difference = np.abs(top - expected)
        print(f"MeshCap test: video preview frame {frame}: mean difference "
              f"{255 * difference.mean():.3f}, max {255 * difference.max():.1f} levels")
        assert top.shape == expected.shape, (top.shape, expected.shape)
        assert 255 * difference.max() < 0.51, frame  # the strip's own 8-bit rounding
    # Frame 0 and frame 2 differ (the subject walks): the frames are not one image twice.
    assert 255 * np.abs(tops[0] - tops[1]).mean() > 1


def _bytes(path):
    with open(path, "rb") as f:
        return f.read()


def test_a_mesh_cache_run_previews_and_a_later_failure_keeps_its_blend_and_pc2():
    folder = os.path.join(WORK, "pc2_out")
    os.makedirs(folder)
    out, pc2 = os.path.join(folder, "out.blend"), os.path.join(folder, "scan_meshcap.pc2")
    strip = os.path.join(folder, "preview.png")
    status, stdout, stderr = _batch("--capture", harness.SAMPLE, "--save", out, "--frames",
                                    "0:3", "--cache", CACHE, "--mesh-cache", "--preview", strip,
                                    "--preview-frames", "2")
    assert status == 0, (status, stdout[-2000:], stderr)
    # The preview plays the Mesh Cache bake: the scan moves between its two frames.
    first, last = _strip_row(strip, 2)
    assert (first < 0.7).any(axis=2).mean() > 0.01, "no scan in the render"
    assert np.abs(first - last).max(axis=2).mean() > 0.005, "the rendered scan did not move"
    assert sorted(os.listdir(folder)) == ["out.blend", "preview.png", "scan_meshcap.pc2"], \
        os.listdir(folder)
    blend, cache = _bytes(out), _bytes(pc2)

    # Fails after the bake (the preview cannot be written): both files stay as they were.
    status, stdout, stderr = _batch("--capture", harness.SAMPLE, "--save", out, "--frames",
                                    "0:4", "--cache", CACHE, "--mesh-cache", "--preview",
                                    strip, "--preview-frames", "1", prelude=FAILING_PREVIEW)
    assert status == 1, (status, stdout[-2000:], stderr)
    assert "baked 4 frames" in stdout, stdout[-2000:]
    _assert_one_line(stderr, 1, "No space left on device")
    assert _bytes(out) == blend, "a failed batch overwrote OUT.blend"
    assert _bytes(pc2) == cache, "a failed batch overwrote the previous run's PC2"
    assert sorted(os.listdir(folder)) == ["out.blend", "preview.png", "scan_meshcap.pc2"], \
        os.listdir(folder)

    # The saved file plays the PC2 beside it by a relative path, not the working copy.
    bpy.ops.wm.open_mainfile(filepath=out)
    obj = bpy.context.scene.meshcap.scan
    assert obj.modifiers["MeshCap Cache"].filepath == "//scan_meshcap.pc2"
    assert bpy.context.scene.meshcap.pc2_path == ""
    assert bpy.context.scene.meshcap.baked_frames == 3


def test_an_unusable_save_exits_2_before_any_work():
    a_file = _blocker(os.path.join(WORK, "save_blocker"))
    a_folder = os.path.join(WORK, "save_is_a_folder.blend")
    os.makedirs(a_folder)
    for save in ("/proc/out.blend", a_folder, os.path.join(a_file, "out.blend")):
        status, stdout, stderr = _batch("--capture", harness.SAMPLE, "--save", save,
                                        "--cache", CACHE)
        assert status == 2, (save, status, stdout[-2000:], stderr)
        _assert_one_line(stderr, 2, f"--save '{save}'")
        assert "MeshCap: 8 cameras" not in stdout, "the capture was imported first"
    assert os.listdir(a_folder) == [] and _bytes(a_file) == b"not a folder\n"


harness.run(globals())
