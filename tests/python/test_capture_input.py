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
