"""`meshcap silhouettes`, `hull` and `calib convert` write as `run` does (util/output_files.h):
a full disk (a file size limit here), a bad input or Ctrl-C leaves the previous output as it was
with no temporary beside it; silhouettes replaces the camera folders of DIR all together at the
end, each whole, so DIR never mixes old and new masks; what a killed command left is removed by
the next one."""

import os
import signal
import subprocess
import sys

from conftest import SAMPLE, SOURCE_DIR, file_size_limit, meshcap_cli, reaped_child, start_until

POSE2SIM = os.path.join(SOURCE_DIR, "tests", "data", "calibration", "pose2sim.toml")
CAMERAS = ["cam%02d" % c for c in range(8)]


def _tree(folder):
    """Every file and folder under `folder`, hidden ones included: path -> bytes (None: folder)."""
    found = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs:
            found[os.path.relpath(os.path.join(root, name), folder)] = None
        for name in files:
            path = os.path.join(root, name)
            with open(path, "rb") as f:
                found[os.path.relpath(path, folder)] = f.read()
    return found


def _previous_masks(out):
    """DIR with a previous run's masks (markers, one frame the new runs do not write) and a file
    of the user's."""
    for camera in CAMERAS:
        (out / camera).mkdir(parents=True)
        for frame in (0, 1, 2, 99):
            (out / camera / ("%06d.png" % frame)).write_text(f"previous {camera} {frame}")
    (out / "notes.txt").write_text("the user's")
    return _tree(out)


def _interrupt(process, seen):
    process.send_signal(signal.SIGINT)
    seen += process.stderr.read()
    assert process.wait(timeout=60) == 130, seen.decode(errors="replace")
    assert seen.count(b"meshcap: cancelling (Ctrl-C again to stop at once)\n") == 1, seen
    # On a line of its own, and no status line drawn after it by a worker still reporting.
    assert seen.endswith(b"\nmeshcap: cancelling (Ctrl-C again to stop at once)\n"
                         b"meshcap: cancelled\n"), seen


def test_ctrl_c_during_silhouettes_leaves_the_previous_masks(tmp_path):
    out = tmp_path / "masks"
    before = _previous_masks(out)
    # Some frames' masks are written by then (into the stage).
    process, seen = start_until(["silhouettes", SAMPLE, "-o", str(out)], rb"frame +[4-9] ")
    _interrupt(process, seen)
    assert _tree(out) == before  # no mask replaced, no stage folder left


def test_silhouettes_replace_every_camera_folder_whole(tmp_path):
    cli = meshcap_cli()
    fresh = tmp_path / "fresh"
    done = subprocess.run([cli, "silhouettes", SAMPLE, "-o", str(fresh), "--frames", "0:3", "-q"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "masks"
    _previous_masks(out)
    done = subprocess.run([cli, "silhouettes", SAMPLE, "-o", str(out), "--frames", "0:3", "-q"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"wrote 24 silhouettes (8 cameras, frames 0:3) to {out}\n" in done.stdout
    # The previous frame 99 went with its folder; the user's file stays.
    expected = _tree(fresh)
    expected["notes.txt"] = b"the user's"
    assert _tree(out) == expected
    assert sorted(os.listdir(out / "cam05")) == ["000000.png", "000001.png", "000002.png"]
    assert (out / "cam05" / "000001.png").read_bytes().startswith(b"\x89PNG")


def test_a_file_where_a_camera_folder_goes_leaves_every_previous_folder(tmp_path):
    out = tmp_path / "masks"
    _previous_masks(out)
    for name in os.listdir(out / "cam03"):
        os.remove(out / "cam03" / name)
    os.rmdir(out / "cam03")
    (out / "cam03").write_text("a file in the way")
    before = _tree(out)
    done = subprocess.run([meshcap_cli(), "silhouettes", SAMPLE, "-o", str(out), "--frames",
                           "0:2", "-q"], capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert f"error: {out / 'cam03'}: cannot move the new file into place" in done.stderr
    assert "previous outputs are kept" in done.stderr, done.stderr
    # cam00 .. cam02 were moved in before cam03 failed: they went back.
    assert _tree(out) == before


def test_the_stage_of_a_killed_silhouettes_run_is_removed_by_the_next(tmp_path):
    out = tmp_path / "masks"
    _previous_masks(out)
    dead = reaped_child()
    stage = out / f".meshcap_partial.{dead}.1"
    (stage / "cam00").mkdir(parents=True)
    (stage / "cam00" / "000000.png").write_bytes(b"x" * 3000)
    done = subprocess.run([meshcap_cli(), "silhouettes", SAMPLE, "-o", str(out), "--frames",
                           "0:1", "-q"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (f"meshcap: removed {stage} (2.9 KiB), left by meshcap process {dead}, which no "
            "longer runs\n") in done.stderr, done.stderr
    assert sorted(os.listdir(out)) == [*CAMERAS, "notes.txt"]


def test_a_full_disk_or_ctrl_c_during_hull_keeps_the_previous_surface(tmp_path):
    cli = meshcap_cli()
    out = tmp_path / "hull.ply"
    out.write_text("previous hull")
    # The surface is about 1 MB.
    done = subprocess.run([cli, "hull", SAMPLE, "--frame", "3", "-o", str(out), "-q"],
                          capture_output=True, text=True, preexec_fn=file_size_limit(100_000))
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert f"error: {out}: writing failed" in done.stderr, done.stderr
    assert os.listdir(tmp_path) == ["hull.ply"] and out.read_text() == "previous hull"
    # A finer grid carves for about 1.5 s after its first progress report.
    process, seen = start_until(
        ["hull", SAMPLE, "--frame", "3", "--voxel", "0.004", "-o", str(out)], rb"hull +1\d%")
    _interrupt(process, seen)
    assert os.listdir(tmp_path) == ["hull.ply"] and out.read_text() == "previous hull"
    # What a killed one left is removed; a completed one replaces the file. The folder of one
    # file may be anyone's: other names of the temporaries' shape, and stage folders, stay.
    dead = reaped_child()
    left = tmp_path / f".hull.ply.{dead}.0.tmp"
    left.write_bytes(b"half")
    others = [f".other.txt.{dead}.0.tmp", f".hull.ply.bak.{dead}.0.tmp",
              f".meshcap_partial.{dead}.1"]
    for name in others:
        (tmp_path / name).write_text("not hull's")
    done = subprocess.run([cli, "hull", SAMPLE, "--frame", "3", "-o", str(out), "-q"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"meshcap: removed {left} (" in done.stderr, done.stderr
    assert done.stderr.count("meshcap: removed") == 1, done.stderr
    assert sorted(os.listdir(tmp_path)) == sorted(["hull.ply", *others])
    assert out.read_bytes().startswith(b"ply\nformat binary_little_endian")


def test_hull_refuses_an_unknown_mesh_format_before_carving(tmp_path):
    out = tmp_path / "hull.xyz"
    done = subprocess.run([meshcap_cli(), "hull", SAMPLE, "--frame", "3", "-o", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert f"error: {out}: unknown mesh format '.xyz'" in done.stderr, done.stderr
    # Refused before the carve's first progress report, and nothing written.
    assert "hull " not in done.stderr.replace(str(out), ""), done.stderr
    assert os.listdir(tmp_path) == []


def test_calib_convert_keeps_the_previous_json_on_a_bad_input_or_a_full_disk(tmp_path):
    cli = meshcap_cli()
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / "calibration.json"
    done = subprocess.run([cli, "calib", "convert", POSE2SIM, str(out)], capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    good = out.read_bytes()
    assert len(good) > 1000
    bad = tmp_path / "bad.toml"
    bad.write_text("[cam_01]\nname = \"cam_01\"\nsize = [ 1920.0,")
    done = subprocess.run([cli, "calib", "convert", str(bad), str(out)], capture_output=True,
                          text=True)
    assert done.returncode == 2, done.stderr
    assert out.read_bytes() == good and os.listdir(out_dir) == ["calibration.json"]
    # Room for a part of the file only.
    done = subprocess.run([cli, "calib", "convert", POSE2SIM, str(out), "--scale", "0.001"],
                          capture_output=True, text=True, preexec_fn=file_size_limit(500))
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    assert f"error: {out}: writing failed" in done.stderr, done.stderr
    assert out.read_bytes() == good and os.listdir(out_dir) == ["calibration.json"]
    # What a killed convert left is removed by the next.
    left = out_dir / f".calibration.json.{reaped_child()}.0.tmp"
    left.write_text("{\"format\": ")
    done = subprocess.run([cli, "calib", "convert", POSE2SIM, str(out), "--scale", "0.001"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"meshcap: removed {left} (" in done.stderr, done.stderr
    assert os.listdir(out_dir) == ["calibration.json"] and out.read_bytes() != good


def test_the_bindings_write_calibration_and_write_mesh_keep_the_previous_file(tmp_path):
    """_core.write_calibration and write_mesh are the functions the CLI writes with."""
    (tmp_path / "calibration.json").write_text("previous calibration")
    (tmp_path / "hull.ply").write_text("previous hull")
    script = f"""
import sys
sys.path.insert(0, {os.path.join(SOURCE_DIR, "tests", "python")!r})
import conftest, numpy as np
from meshcap import _core
calibration = _core.read_calibration({os.path.join(SAMPLE, "calibration.json")!r})
V = np.random.default_rng(0).random((5000, 3))
F = np.arange(4998, dtype=np.int32)[:, None] + np.arange(3, dtype=np.int32)
for write in (lambda: _core.write_calibration(calibration, {str(tmp_path / "calibration.json")!r}),
              lambda: _core.write_mesh({str(tmp_path / "hull.ply")!r}, V, F, binary=True)):
    try:
        write()
        print("written")
    except ValueError as e:
        print(e)
"""
    done = subprocess.run([sys.executable, "-B", "-c", script], capture_output=True, text=True,
                          preexec_fn=file_size_limit(1000))
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [
        f"{tmp_path / 'calibration.json'}: writing failed (File too large)",
        f"{tmp_path / 'hull.ply'}: writing failed (File too large)"], done.stdout
    assert sorted(os.listdir(tmp_path)) == ["calibration.json", "hull.ply"]
    assert (tmp_path / "calibration.json").read_text() == "previous calibration"
    assert (tmp_path / "hull.ply").read_text() == "previous hull"
