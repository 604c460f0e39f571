"""Capture folders that used to be read wrongly without a word, through the CLI and _core: a gap
in a camera's frame numbers (which --trim turned into a camera shifted by one frame) is refused
with status 2 naming the missing file, unpadded frame numbers are read in numeric order, hidden
files are no frames, and masks for an unknown camera or a misspelled calibration field are
warned about."""

import json
import os
import shutil
import subprocess

import pytest

from conftest import SAMPLE, meshcap_cli
from meshcap import _core

CAMERAS = ("cam00", "cam03", "cam05")


def _capture(root, frames, name=lambda f: f"{f:06d}.jpg"):
    """Three of the sample's cameras with their first `frames` frames, named by name(f)."""
    calibration = json.load(open(os.path.join(SAMPLE, "calibration.json")))
    calibration["cameras"] = [c for c in calibration["cameras"] if c["name"] in CAMERAS]
    os.makedirs(root)
    (root / "calibration.json").write_text(json.dumps(calibration))
    os.makedirs(root / "backgrounds")
    for camera in CAMERAS:
        os.makedirs(root / "cameras" / camera)
        for f in range(frames):
            shutil.copy(os.path.join(SAMPLE, "cameras", camera, f"{f:06d}.jpg"),
                        root / "cameras" / camera / name(f))
        shutil.copy(os.path.join(SAMPLE, "backgrounds", f"{camera}.png"), root / "backgrounds")
    return root


def test_a_gap_in_the_frame_numbers_is_refused_naming_the_missing_file(tmp_path):
    cli = meshcap_cli()
    root = _capture(tmp_path / "gap", 6)
    os.remove(root / "cameras" / "cam03" / "000003.jpg")
    expected = ("camera 'cam03': frame 3 (000003.jpg) is missing: cam03 goes from 000002.jpg to "
                "000004.jpg")
    done = subprocess.run([cli, "run", str(root), "-o", str(tmp_path / "out"), "--trim", "-q"],
                          capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert expected in done.stderr, done.stderr
    with pytest.raises(ValueError, match="frame 3 \\(000003.jpg\\) is missing"):
        _core.open_capture(str(root), trim=True)
    # The last frame missing is what --trim is for: where cam03 ends is named.
    shutil.copy(os.path.join(SAMPLE, "cameras", "cam03", "000003.jpg"), root / "cameras" / "cam03")
    os.remove(root / "cameras" / "cam03" / "000005.jpg")
    done = subprocess.run([cli, "info", str(root)], capture_output=True, text=True)
    assert done.returncode == 2
    assert "cam03 ends at cam03/000004.jpg" in done.stderr, done.stderr
    assert _core.open_capture(str(root), trim=True).frame_count == 5


def test_unpadded_frame_numbers_are_read_in_numeric_order(tmp_path):
    root = _capture(tmp_path / "unpadded", 12, name=lambda f: f"{f}.jpg")
    # A macOS resource fork beside them is no frame.
    (root / "cameras" / "cam00" / "._3.jpg").write_bytes(b"\x00\x05\x16\x07")
    capture = _core.open_capture(str(root))
    assert capture.frame_count == 12
    for source in capture.cameras:
        assert [os.path.basename(str(f)) for f in source.frames] == [f"{f}.jpg" for f in range(12)]


def test_unknown_masks_and_a_misspelled_field_are_warned(tmp_path):
    cli = meshcap_cli()
    root = _capture(tmp_path / "warned", 3)
    os.makedirs(root / "masks" / "cam99")
    calibration = json.loads((root / "calibration.json").read_text())
    calibration["cameras"][1]["dsit"] = calibration["cameras"][1].pop("dist")
    (root / "calibration.json").write_text(json.dumps(calibration))
    done = subprocess.run([cli, "info", str(root)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"warning: {root / 'masks' / 'cam99'}: no camera 'cam99'" in done.stderr, done.stderr
    assert ("camera 'cam03': unknown field 'dsit' ignored (did you mean 'dist'?)"
            in done.stderr), done.stderr
    warnings = _core.open_capture(str(root)).warnings
    assert len(warnings) == 2, warnings


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg not installed")
def test_frames_resized_after_calibrating_are_named_and_calib_convert_fits_them(tmp_path):
    """All eight cameras at half size: refused with the fix named; after `calib convert
    --fit-frames` the hull carves the body of the full-size capture's volume."""
    cli = meshcap_cli()
    root = tmp_path / "half"
    os.makedirs(root / "backgrounds")
    shutil.copy(os.path.join(SAMPLE, "calibration.json"), root / "calibration.json")
    for camera in [f"cam{c:02d}" for c in range(8)]:
        os.makedirs(root / "cameras" / camera)
        for source, target in (
                (os.path.join(SAMPLE, "cameras", camera, "%06d.jpg"),
                 root / "cameras" / camera / "%06d.png"),
                (os.path.join(SAMPLE, "backgrounds", f"{camera}.png"),
                 root / "backgrounds" / f"{camera}.png")):
            subprocess.run(["ffmpeg", "-v", "error", "-i", source, "-frames:v", "2",
                            "-vf", "scale=160:160:flags=area", str(target)], check=True)
    refused = subprocess.run([cli, "hull", str(root), "--frame", "0", "-o",
                              str(tmp_path / "h.ply")], capture_output=True, text=True)
    assert refused.returncode == 2, refused.stderr
    assert ("frame 0 is 160x160 but calibration.json says 320x320; the aspect ratio is the same: "
            "if the frames were resized after calibrating, 'meshcap calib convert "
            "calibration.json fitted.json --fit-frames .' in the capture folder rescales each "
            "camera's intrinsics to its frames" in refused.stderr), refused.stderr

    done = subprocess.run([cli, "calib", "convert", "calibration.json", str(tmp_path / "fitted.json"),
                           "--fit-frames", "."], capture_output=True, text=True, cwd=root)
    assert done.returncode == 0, done.stderr
    assert "8 cameras (cam00 160x160," in done.stdout, done.stdout
    fitted = json.load(open(tmp_path / "fitted.json"))["cameras"][0]
    original = json.load(open(os.path.join(SAMPLE, "calibration.json")))["cameras"][0]
    assert fitted["K"][0][0] == pytest.approx(original["K"][0][0] / 2, abs=1e-9)
    assert fitted["K"][0][2] == pytest.approx((original["K"][0][2] + 0.5) / 2 - 0.5, abs=1e-9)
    # --resize, for every camera at once, gives the same.
    done = subprocess.run([cli, "calib", "convert", str(root / "calibration.json"),
                           str(tmp_path / "resized.json"), "--resize", "160x160"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert json.load(open(tmp_path / "resized.json")) == json.load(open(tmp_path / "fitted.json"))
    shutil.move(tmp_path / "resized.json", root / "calibration.json")

    def volume(capture):
        out = subprocess.run([cli, "hull", str(capture), "--frame", "0", "-o",
                              str(tmp_path / "h.ply"), "-q"], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return float(out.stdout.split("volume:")[1].split()[0])
    full, half = volume(SAMPLE), volume(root)
    assert full == pytest.approx(0.0819, abs=0.0005)
    assert half == pytest.approx(full, rel=0.03), (half, full)  # 0.0808 against 0.0819
