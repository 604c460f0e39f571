"""FFmpeg's own log stays out of MeshCap's output: a broken video is named by MeshCap's message
alone ("moov atom not found" and "File ended prematurely" were printed beside it), and a user who
sets OPENCV_FFMPEG_LOGLEVEL gets FFmpeg's messages back. A complete .mkv whose first timestamp is
1 s is not warned as cut short (OpenCV counts its frames from time 0)."""

import json
import os
import shutil
import subprocess

import pytest

from conftest import SAMPLE, meshcap_cli

FFMPEG = shutil.which("ffmpeg")
pytestmark = pytest.mark.skipif(FFMPEG is None, reason="ffmpeg not installed")


def _capture(root, name, ffmpeg_options, extension):
    """A one-camera capture of the sample's cam00, its first 12 frames as cameras/cam00.EXT."""
    calibration = json.load(open(os.path.join(SAMPLE, "calibration.json")))
    calibration["cameras"] = [c for c in calibration["cameras"] if c["name"] == "cam00"]
    folder = root / name
    os.makedirs(folder / "cameras")
    (folder / "calibration.json").write_text(json.dumps(calibration))
    video = folder / "cameras" / f"cam00.{extension}"
    subprocess.run([FFMPEG, "-v", "error", "-y", "-framerate", "25", "-i",
                    os.path.join(SAMPLE, "cameras", "cam00", "%06d.jpg"), "-frames:v", "12",
                    *ffmpeg_options, str(video)], check=True)
    return folder, video


def _cut(video, fraction):
    video.write_bytes(video.read_bytes()[:int(video.stat().st_size * fraction)])


def _info(folder, **environment):
    env = {k: v for k, v in os.environ.items() if k != "OPENCV_FFMPEG_LOGLEVEL"}
    env.update(environment)
    return subprocess.run([meshcap_cli(), "info", str(folder)], capture_output=True, text=True,
                          env=env)


def test_a_truncated_mp4_is_named_without_ffmpegs_messages(tmp_path):
    folder, video = _capture(tmp_path, "cut", ["-c:v", "libx264", "-pix_fmt", "yuv444p"], "mp4")
    _cut(video, 0.5)
    done = _info(folder)
    assert done.returncode == 2, done.stderr
    assert done.stderr == (
        f"meshcap: error: {video}: camera 'cam00': cannot open the video "
        f"({video.stat().st_size} bytes: not a video OpenCV's FFmpeg backend reads, or cut short; "
        "an MP4 or MOV cut before its index, written at its end, cannot be opened)\n")
    assert "moov atom" not in done.stdout

    # Asked for, FFmpeg's messages come back (OpenCV prints them to stdout).
    loud = _info(folder, OPENCV_FFMPEG_LOGLEVEL="16")
    assert loud.returncode == 2
    assert "moov atom not found" in loud.stdout + loud.stderr
    assert f"{video}: camera 'cam00': cannot open the video" in loud.stderr


def test_a_video_cut_while_decoding_is_warned_without_ffmpegs_messages(tmp_path):
    folder, video = _capture(tmp_path, "decode", ["-c:v", "ffv1"], "mkv")
    _cut(video, 13 / 24)
    done = _info(folder)
    assert done.returncode == 0, done.stderr
    warnings = done.stderr.splitlines()
    assert len(warnings) == 1, done.stderr
    assert warnings[0].startswith(
        f"warning: {video}: camera 'cam00': decoding stopped at frame "), warnings
    assert "of the expected 12" in warnings[0], warnings
    assert "ended prematurely" not in done.stdout + done.stderr


def test_a_complete_mkv_that_starts_at_1_s_is_not_warned(tmp_path):
    folder, video = _capture(tmp_path, "offset", ["-c:v", "ffv1", "-output_ts_offset", "1"],
                             "mkv")
    done = _info(folder)
    assert done.returncode == 0, done.stderr
    assert done.stderr == "", done.stderr
    assert "video cam00.mkv       12" in done.stdout, done.stdout
