"""Bad input on the command line and uneven captures: every bad argument exits with status 2,
`meshcap run` takes the same tracking flags as `meshcap track`, a capture whose cameras have
different frame counts is rejected naming them, or cut to the shortest with --trim (CLI) or
trim=True (Python) with a warning, and an empty silhouette is reported while the hull goes on."""

import json
import os
import re
import shutil
import struct
import subprocess
import zlib

import numpy as np
import pytest

from conftest import SAMPLE, SOURCE_DIR, meshcap_cli
from meshcap import _core

CAMERAS = ("cam00", "cam02", "cam05")
FRAMES = 6  # cam05 keeps one frame fewer


@pytest.fixture(scope="module")
def uneven(tmp_path_factory):
    """Three of the sample's cameras, six frames each but the last camera five."""
    root = tmp_path_factory.mktemp("uneven")
    calibration = json.load(open(os.path.join(SAMPLE, "calibration.json")))
    calibration["cameras"] = [c for c in calibration["cameras"] if c["name"] in CAMERAS]
    (root / "calibration.json").write_text(json.dumps(calibration))
    for name in CAMERAS:
        os.makedirs(root / "cameras" / name)
        count = FRAMES - 1 if name == CAMERAS[-1] else FRAMES
        for f in range(count):
            shutil.copy(os.path.join(SAMPLE, "cameras", name, f"{f:06d}.jpg"),
                        root / "cameras" / name)
        os.makedirs(root / "backgrounds", exist_ok=True)
        shutil.copy(os.path.join(SAMPLE, "backgrounds", f"{name}.png"), root / "backgrounds")
    return root


def test_bad_arguments_exit_with_status_2(tmp_path):
    cli = meshcap_cli()
    for arguments in (["run", SAMPLE],  # no -o
                      ["run", SAMPLE, "-o", str(tmp_path), "--t-match", "abc"],
                      ["track", SAMPLE, "-o", str(tmp_path), "--no-such-flag"],
                      ["flow", "a.png", "b.png", "-o", str(tmp_path / "f.flo"), "--backend", "x"],
                      # stoi read the leading digits of these: frames 1:12, 3:8, 0:4 (exit 0)
                      ["track", SAMPLE, "-o", str(tmp_path), "--frames", "1e1:12"],
                      ["run", SAMPLE, "-o", str(tmp_path), "--frames", "3.5:8"],
                      ["silhouettes", SAMPLE, "-o", str(tmp_path), "--frames", "0:4x"]):
        done = subprocess.run([cli, *arguments], capture_output=True, text=True)
        assert done.returncode == 2, (arguments, done.returncode, done.stderr)
    assert subprocess.run([cli, "run", "--help"], capture_output=True).returncode == 0


def test_run_takes_the_tracking_flags_of_track():
    cli = meshcap_cli()
    helps = {command: subprocess.run([cli, command, "--help"], capture_output=True,
                                     text=True).stdout for command in ("run", "track")}
    for flag in ("--median-conf", "--tr-sil", "--sil-consistency", "--epipolar-px",
                 "--max-features", "--contrast", "--corner-size", "--corner-quality",
                 "--warp-error", "--merge-distance", "--multi-view", "--threads", "--trim",
                 "--guided", "--corners", "--fb-error"):
        for command, text in helps.items():
            assert flag in text, f"meshcap {command} has no {flag}"


# Each tracking keyword of _core.run and _core.track with a value its option refuses: the
# message names the keyword (as the CLI names the flag), not the C++ field, so the keyword
# reached that field and the caller reads the name they wrote.
BAD_KEYWORDS = {"median_conf": -1.0, "sil_consistency": 2.0, "epipolar_px": -1.0,
                "max_features": -1, "contrast_threshold": -1.0, "merge_distance": -1.0,
                "threads": -1, "corners": -1, "visibility_slack": -1.0, "max_fb_error": -1.0,
                "t_match": 2.0, "t_sil": 2.0, "recover_band": 0.0}
# run's own keywords (fields named in words, a keyword longer than its flag).
BAD_RUN_KEYWORDS = {"t_dist": -1.0, "voxel": -1.0, "fit_weight": -1.0,
                    "contour_proxy_vertices": 5, "contour_track_weight": -1.0,
                    # flags that had no keyword before the keywords came from run_options.h
                    "warp_error": -1.0, "late_window": 0, "contour_search": -1.0,
                    "fit_spacing": -1.0, "corner_quality": -1.0, "contour_rim": 2.0,
                    "fit_iterations": 0, "corner_size": 1.0}


def test_python_run_takes_the_tracking_keywords(tmp_path):
    scan = os.path.join(SAMPLE, "scan.obj")
    for key, value in BAD_KEYWORDS.items():
        with pytest.raises(ValueError, match=f"^{key} .*must be"):
            _core.run(str(tmp_path / "nowhere"), scan, str(tmp_path), **{key: value})
        with pytest.raises(ValueError, match=f"^{key} .*must be"):
            _core.track(str(tmp_path / "nowhere"), **{key: value})
    for key, value in BAD_RUN_KEYWORDS.items():
        with pytest.raises(ValueError, match=f"^{key} .*must be"):
            _core.run(str(tmp_path / "nowhere"), scan, str(tmp_path), **{key: value})
    with pytest.raises(ValueError, match=r"^t_dist must be > 0 \(metres\)$"):
        _core.run(str(tmp_path / "nowhere"), scan, str(tmp_path), t_dist=0.0)
    # Valid values are parsed before the capture is opened: a missing folder is what fails.
    with pytest.raises(ValueError, match="nowhere"):
        _core.run(str(tmp_path / "nowhere"), os.path.join(SAMPLE, "scan.obj"), str(tmp_path),
                  guided=False, corners=0, visibility_slack=0.0, max_fb_error=1.0,
                  median_conf=30.0, sil_consistency=0.5, epipolar_px=2.0, max_features=100,
                  contrast_threshold=0.02, merge_distance=0.0, multi_view=False, threads=1,
                  flow_margin=8, trim=True)
    # A value of the wrong type names its keyword (pybind11's RuntimeError named neither).
    for key, value in (("t_dist", "abc"), ("frame_range", (1.5, 4)), ("frame_range", (1, 2, 3))):
        with pytest.raises(ValueError, match=f"option '{key}': .* is not of its type"):
            _core.run(str(tmp_path / "nowhere"), scan, str(tmp_path), **{key: value})
    with pytest.raises(ValueError, match=r"unknown option 'bogus' \(help\(meshcap._core.run\)"):
        _core.run(str(tmp_path / "nowhere"), os.path.join(SAMPLE, "scan.obj"), str(tmp_path),
                  bogus=1)
    with pytest.raises(ValueError, match=r"unknown option 'late_widow' \(did you mean late_window\?\)"):
        _core.run(str(tmp_path / "nowhere"), scan, str(tmp_path), late_widow=3)


def test_every_flag_of_run_is_a_keyword_with_its_default():
    # Every setting flag of `meshcap run --help` is a keyword of _core.run, with its default:
    # both come from run_options.h's table.
    out = subprocess.run([meshcap_cli(), "run", "--help"], capture_output=True, text=True)
    flags = set(re.findall(r"^\s+(?:-\w, )?--([a-z][a-z-]*)", out.stdout, re.M))
    not_settings = {"scan", "frames", "flow-set", "cache", "no-report", "output", "quiet",
                    "help", "verbose"}
    spelled_out = {"contrast": "contrast_threshold", "fb-error": "max_fb_error",
                   "contour-proxy": "contour_proxy_vertices"}
    defaults = _core.defaults()
    keywords = {spelled_out.get(f, f.replace("-", "_")) for f in flags - not_settings}
    assert len(keywords) >= 50, sorted(flags)
    assert keywords == set(defaults) - {"seed", "flow_margin"}, keywords ^ set(defaults)
    assert defaults["t_dist"] == 0.15 and defaults["late_window"] == 4
    assert defaults["align"] == "auto" and defaults["flow"] == "fast"
    assert defaults["seed"] == 0 and defaults["flow_margin"] == 24


def test_uneven_capture_is_rejected_or_trimmed(uneven, tmp_path):
    cli = meshcap_cli()
    rejected = subprocess.run([cli, "track", str(uneven), "-o", str(tmp_path / "a"), "-q"],
                              capture_output=True, text=True)
    assert rejected.returncode == 2
    assert "different frame counts (cam00: 6, cam02: 6, cam05: 5)" in rejected.stderr
    assert "--trim" in rejected.stderr

    trimmed = subprocess.run([cli, "track", str(uneven), "-o", str(tmp_path / "b"), "-q",
                              "--trim"], capture_output=True, text=True)
    assert trimmed.returncode == 0, trimmed.stderr
    assert "warning: cameras have different frame counts" in trimmed.stderr
    assert "trimmed to 5" in trimmed.stderr
    tracks = np.load(tmp_path / "b" / "tracks.npz")
    assert list(tracks["frames"]) == [0, 1, 2, 3, 4]
    assert tracks["positions"].shape[1] > 0

    with pytest.raises(ValueError, match="different frame counts"):
        _core.track(str(uneven))
    result = _core.track(str(uneven), trim=True)
    assert list(result["frames"]) == [0, 1, 2, 3, 4]
    assert any("trimmed to 5" in w for w in result["stats"]["warnings"]), result["stats"]
    assert result["positions"].shape == tracks["positions"].shape


def test_an_empty_silhouette_is_reported_and_the_hull_goes_on(uneven, tmp_path):
    cli = meshcap_cli()
    # cam02's frame 0 is its clean plate: no subject there.
    root = tmp_path / "empty"
    shutil.copytree(uneven, root)
    os.remove(root / "cameras" / "cam02" / "000000.jpg")
    shutil.copy(root / "backgrounds" / "cam02.png", root / "cameras" / "cam02" / "000000.png")
    done = subprocess.run([cli, "hull", str(root), "--frame", "0", "-o", str(tmp_path / "h.ply"),
                           "-q", "--trim"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "warning: camera 'cam02': frame 0: empty silhouette" in done.stderr
    volume = float(next(line.split()[1] for line in done.stdout.splitlines()
                        if line.startswith("volume:")))
    assert 0.12 < volume < 0.3, volume  # the two other cameras' hull: 0.18 m^3 measured
    # Frame 1 has all three: a tighter hull.
    done = subprocess.run([cli, "hull", str(root), "--frame", "1", "-o", str(tmp_path / "h1.ply"),
                           "-q", "--trim"], capture_output=True, text=True)
    tighter = float(next(line.split()[1] for line in done.stdout.splitlines()
                         if line.startswith("volume:")))
    assert tighter < 0.8 * volume, (tighter, volume)  # 0.10 m^3 measured


def test_a_defective_scan_is_reported_and_animated(tmp_path):
    cli = meshcap_cli()
    lines = open(os.path.join(SAMPLE, "scan.obj")).read().splitlines()
    count = sum(line.startswith("v ") for line in lines)
    # An isolated vertex and a zero-area triangle (three collinear vertices near the body).
    lines += ["v 3 3 3", "v 0 0 0.5", "v 0.1 0 0.5", "v 0.2 0 0.5",
              f"f {count + 2} {count + 3} {count + 4}"]
    scan = tmp_path / "scan.obj"
    scan.write_text("\n".join(lines) + "\n")
    shutil.copy(os.path.join(SAMPLE, "scan.mtl"), tmp_path)
    out = tmp_path / "run"
    done = subprocess.run([cli, "run", SAMPLE, "--scan", str(scan), "-o", str(out), "--frames",
                           "0:3", "-q", "--no-report"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    expected = "1 degenerate triangles, 0 non-manifold edges, 1 isolated vertices"
    assert expected in done.stderr
    with open(out / "run.json") as f:
        assert any(expected in w for w in json.load(f)["warnings"])
    with open(out / "metrics.json") as f:
        metrics = json.load(f)
    # The zero-area triangle is left out of the quality: the scan's own 0.49 (not infinite).
    assert 0.45 < metrics["scan_triangle_quality"] < 0.55, metrics["scan_triangle_quality"]
    from meshcap.core import pc2
    frames = pc2.read(out / "anim.pc2")[0]
    assert np.isfinite(frames).all() and frames.shape[1] == count + 4


def test_info_check_lists_every_unusable_frame(tmp_path):
    """`meshcap info --check` decodes the whole capture and names each broken image, where a
    plain `info` (and a run, until it reaches them) does not see them."""
    cli = meshcap_cli()
    root = tmp_path / "broken"
    shutil.copytree(SAMPLE, root, ignore=shutil.ignore_patterns("ground_truth"))
    cut = root / "cameras" / "cam03" / "000017.jpg"
    cut.write_bytes(cut.read_bytes()[:3000])
    (root / "cameras" / "cam05" / "000004.jpg").write_bytes(b"")
    # Cut, but ending in an end-of-image marker: OpenCV decodes it, its lower half grey.
    patched = root / "cameras" / "cam06" / "000009.jpg"
    patched.write_bytes(patched.read_bytes()[:6000] + b"\xff\xd9")

    plain = subprocess.run([cli, "info", str(root)], capture_output=True, text=True)
    assert plain.returncode == 0, plain.stderr
    # A bad frame 0 stops a plain info; --check lists it with the others.
    first = root / "cameras" / "cam01" / "000000.jpg"
    first.write_bytes(first.read_bytes()[:2000])
    plain = subprocess.run([cli, "info", str(root)], capture_output=True, text=True)
    assert plain.returncode == 2 and "000000.jpg" in plain.stderr, plain.stderr

    checked = subprocess.run([cli, "info", str(root), "--check", "--json"], capture_output=True,
                             text=True)
    assert checked.returncode == 2
    problems = json.loads(checked.stdout)["problems"]
    assert problems == [
        f"{first}: camera 'cam01': frame 0: truncated JPEG (no end-of-image marker)",
        f"{cut}: camera 'cam03': frame 17: truncated JPEG (no end-of-image marker)",
        f"{root / 'cameras' / 'cam05' / '000004.jpg'}: camera 'cam05': frame 4: "
        "empty file (truncated image)",
        f"{patched}: camera 'cam06': frame 9: corrupt JPEG data: premature end of data segment"]
    assert "4 unusable images" in checked.stderr
    assert _core.check_capture(str(root)) == problems
    # -q: the problems and the error, no progress line (it was refused as an unknown option).
    quiet = subprocess.run([cli, "info", str(root), "--check", "-q"], capture_output=True,
                           text=True)
    assert quiet.returncode == 2, quiet.stderr
    assert "%" not in quiet.stderr and quiet.stderr.count("problem: ") == 4, quiet.stderr

    seen = []
    assert _core.check_capture(SAMPLE, progress=lambda p: seen.append(p["frame"])) == []
    assert len(seen) == 8 * 24
    with pytest.raises(_core.CancelledError):
        _core.check_capture(SAMPLE, progress=lambda p: False)


def _write_png(path, grey):
    """An 8-bit greyscale PNG of a uint8 array (no image library in Debian's Python here)."""
    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data +
                struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))
    h, w = grey.shape
    rows = b"".join(b"\0" + grey[y].tobytes() for y in range(h))
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def test_a_camera_empty_in_every_frame_abstains_and_tracking_goes_on(tmp_path):
    """One camera's masks all empty (a lens cap, a camera pointed away): its projections used to
    count as outside the silhouettes, every trajectory missed the 0.9 consistency and the run
    stopped with 'relax --t-conf or --t-sil'. It abstains now; each frame is reported."""
    root = tmp_path / "capped"
    shutil.copytree(SAMPLE, root, ignore=shutil.ignore_patterns("ground_truth"))
    blank = np.zeros((320, 320), np.uint8)
    os.makedirs(root / "masks" / "cam03")
    for f in range(24):
        _write_png(root / "masks" / "cam03" / f"{f:06d}.png", blank)
    result = _core.track(str(root), frames=(0, 6), cache_dir=str(tmp_path / "cache"))
    assert result["positions"].shape[1] > 100, result["stats"]
    warnings = result["stats"]["warnings"]
    assert any("cam03" in w and "empty" in w for w in warnings), warnings
    # TR_SIL is the fraction of the (frame, camera) pairs with a silhouette: 6 x 7.
    stats = result["stats"]
    assert stats["tr_sil_fraction"] == 0.3 and stats["tr_sil_views"] == 42, stats
    assert stats["tr_sil"] == pytest.approx(12.6), stats
    done = subprocess.run([meshcap_cli(), "track", str(root), "-o", str(tmp_path / "out"),
                           "--frames", "0:6", "--cache", str(tmp_path / "cache"), "-q"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (", above TR_SIL (0.3 of 6 frames x 8 cameras (less 6 with an empty silhouette) = "
            "12.6 projections inside silhouettes) ") in done.stderr, done.stderr


def test_no_trajectory_left_quotes_t_sil_as_set_and_what_it_came_to(tmp_path):
    """--t-sil is a fraction of frames x cameras; the error quoted only the count it came to
    ("above TR_SIL = 24"), which is not what was set. The Tracking panel calls it TR_SIL."""
    from meshcap.core.text import in_blender_terms
    cli = meshcap_cli()
    # No trajectory passes 1 (its count must exceed every projection of 3 frames x 8 cameras).
    done = subprocess.run([cli, "track", SAMPLE, "-o", str(tmp_path / "a"), "--frames", "0:3",
                           "--cache", str(tmp_path / "cache"), "--t-sil", "1", "-q"],
                          capture_output=True, text=True)
    assert done.returncode == 1, done.stderr
    failed = [line for line in done.stderr.splitlines() if line.startswith("meshcap: failed: ")]
    assert len(failed) == 1, done.stderr
    error = failed[0]
    found = re.search(r" 0 above TR_SIL = (.*?)\): (.*)$", error)
    assert found, error
    assert found.group(1) == "1 of 3 frames x 8 cameras = 24 projections inside silhouettes", error
    assert found.group(2) == ("no trajectory projects into enough silhouettes: check the "
                              "silhouettes (meshcap silhouettes) and the camera poses before "
                              "relaxing --t-sil or --sil-consistency"), error
    assert "before relaxing TR_SIL or --sil-consistency" in in_blender_terms(error), error

    # Set as a count, it is quoted as one, and that is the flag to relax.
    done = subprocess.run([cli, "track", SAMPLE, "-o", str(tmp_path / "a"), "--frames", "0:3",
                           "--cache", str(tmp_path / "cache"), "--tr-sil", "24", "-q"],
                          capture_output=True, text=True)
    assert done.returncode == 1, done.stderr
    assert (" 0 above TR_SIL = 24 projections inside silhouettes (--tr-sil, of 3 frames x 8 "
            "cameras)): ") in done.stderr, done.stderr
    assert "before relaxing --tr-sil or --sil-consistency" in done.stderr, done.stderr

    # The counts `meshcap track` prints: the default fraction, 0.3 x 24.
    done = subprocess.run([cli, "track", SAMPLE, "-o", str(tmp_path / "a"), "--frames", "0:3",
                           "--cache", str(tmp_path / "cache"), "-q"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert ", above TR_SIL (0.3 of 3 frames x 8 cameras = 7.2 projections inside silhouettes) " \
        in done.stderr, done.stderr


def test_info_check_progress_never_goes_back():
    """The cameras are decoded in parallel; each report's count used to be taken before the
    lock, so a slower worker printed 30% after another's 34%."""
    cli = meshcap_cli()
    done = subprocess.run([cli, "info", SAMPLE, "--check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    percents = [int(m.group(1)) for m in re.finditer(r"check\s+(\d+)%", done.stderr)]
    assert len(percents) > 50, done.stderr  # the status line was parsed
    assert percents == sorted(percents), percents
    assert percents[-1] == 100
    fractions = []
    assert _core.check_capture(SAMPLE, progress=lambda p: fractions.append(p["fraction"])) == []
    assert fractions == sorted(fractions) and fractions[-1] == 1.0



def test_silhouettes_progress_never_goes_back(tmp_path):
    done = subprocess.run([meshcap_cli(), "silhouettes", SAMPLE, "-o", str(tmp_path), "--frames",
                           "0:8"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    percents = [int(m.group(1)) for m in re.finditer(r"silhouettes\s+(\d+)%", done.stderr)]
    assert len(percents) > 30 and percents == sorted(percents), percents


def test_flow_eval_finds_the_repository_data_from_any_folder_and_flow_names_a_missing_image(
        tmp_path):
    """flow-eval sought data/middlebury only up from the current folder; outside the checkout it
    failed on RubberWhale/frame10.png after an OpenCV warning."""
    cli = meshcap_cli()
    done = subprocess.run([cli, "flow-eval", "--methods", "fast", "--no-large"], cwd=tmp_path,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    means = [line.split() for line in done.stdout.splitlines() if line.startswith("mean")]
    assert len(means) == 1 and 0 < float(means[0][2]) < 1.0, done.stdout  # AEPE [px]
    assert "WARN" not in done.stderr, done.stderr

    done = subprocess.run([cli, "flow-eval", "--methods", "fast", "--no-large", "--data",
                           str(tmp_path)], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr == (f"meshcap: error: --data {tmp_path}: no RubberWhale/frame10.png "
                           "(expected RubberWhale/ Dimetrodon/ Grove2/ Venus/, each with "
                           "frame10.png, frame11.png and flow10.flo)\n"), done.stderr
    assert not done.stdout  # no table header before the error

    frame = os.path.join(SOURCE_DIR, "data", "middlebury", "RubberWhale", "frame10.png")
    done = subprocess.run([cli, "flow", str(tmp_path / "none.png"), frame, "-o",
                           str(tmp_path / "f.flo")], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr == f"meshcap: error: {tmp_path / 'none.png'}: no such file\n"


def _error_line(stderr):
    lines = [line for line in stderr.split("\n") if "meshcap: error:" in line]
    assert len(lines) == 1, stderr
    return lines[0]


def _sample_scan(folder, name, scale=1.0, shift=(0.0, 0.0, 0.0)):
    """The sample's scan.obj with every vertex scaled then shifted [m], as folder/name."""
    lines = open(os.path.join(SAMPLE, "scan.obj")).read().splitlines()
    moved = [" ".join(["v"] + [str(scale * float(x) + d) for x, d in zip(line.split()[1:4], shift)])
             if line.startswith("v ") else line for line in lines]
    scan = folder / name
    scan.write_text("\n".join(moved) + "\n")
    shutil.copy(os.path.join(SAMPLE, "scan.mtl"), folder)
    return scan


def test_an_error_after_progress_starts_a_line_of_its_own(tmp_path):
    """The status line has no newline; an error used to be printed on its end
    ("hull 100%  0.4 s   meshcap: error: ...")."""
    cli = meshcap_cli()
    scan = _sample_scan(tmp_path, "scan_mm.obj", scale=1000)
    # Bytes: text mode would turn the status line's \r into newlines.
    done = subprocess.run([cli, "run", SAMPLE, "--scan", str(scan), "-o", str(tmp_path / "a"),
                           "--frames", "0:3", "--no-report"], capture_output=True)
    stderr = done.stderr.decode()
    assert done.returncode == 2
    assert "\rhull" in stderr, stderr  # a status line was drawn
    assert _error_line(stderr).startswith("meshcap: error: "), stderr
    assert "times the size" in stderr

    root = tmp_path / "cut"
    shutil.copytree(SAMPLE, root, ignore=shutil.ignore_patterns("ground_truth"))
    frame = root / "cameras" / "cam03" / "000001.jpg"
    frame.write_bytes(frame.read_bytes()[:2000])
    done = subprocess.run([cli, "track", str(root), "-o", str(tmp_path / "b"), "--frames",
                           "0:3"], capture_output=True)
    stderr = done.stderr.decode()
    assert done.returncode == 2
    assert "\r" in stderr, stderr
    assert _error_line(stderr) == (
        f"meshcap: error: {frame}: camera 'cam03': frame 1: truncated JPEG (no end-of-image "
        "marker)"), stderr


def test_a_scan_in_millimetres_is_refused_before_tracking_with_align_none_too(tmp_path):
    """--align none refused a scan in millimetres only after the tracking (18 s on the sample,
    minutes on a long capture: CheckScanOnTracks); now its size is checked against the visual
    hull of the first frame as --align auto does, with the same message, though only beyond 8x
    (a unit mistake). A scan of the right size left elsewhere is not refused by that check: its
    place is checked after the tracking."""
    cli = meshcap_cli()
    scan = _sample_scan(tmp_path, "scan_mm.obj", scale=1000)

    def run(*flags, out="out", cache="cache"):
        done = subprocess.run([cli, "run", SAMPLE, "--scan", str(scan), "-o",
                               str(tmp_path / out), "--cache", str(tmp_path / cache),
                               "--no-report", *flags], capture_output=True)
        return done.returncode, done.stderr.decode()

    code, aligned = run("--align", "auto", out="a", cache="ca")
    assert code == 2, aligned
    expected = (f"meshcap: error: {scan}: the scan is 1013.7")  # 1000x, and the hull is 1.01x
    assert _error_line(aligned).startswith(expected), aligned
    for flags in (["--align", "none"],
                  # the size check carves at 1 cm at most: a --voxel over the hull's budget
                  # (2.1 G voxels of 1 mm), which nothing else of this run carves, is not used
                  ["--align", "none", "--voxel", "0.001"]):
        code, stderr = run(*flags)
        assert code == 2, (flags, stderr)
        line = _error_line(stderr)
        # The aligned path's own message, with the wider bounds of a scan left where it is.
        assert line == _error_line(aligned).replace("1/3..3", "1/8..8"), (flags, stderr)
        assert "for the visual hull at frame 0), outside 1/8..8; it is probably in millimetres: " \
            "scale it by 0.001 to metres" in line, line
        # Before the tracking: its progress was never drawn (the hull's was), and the cache
        # folder, created and probed before any work, holds nothing of it.
        assert "\rhull" in stderr, stderr
        assert not re.search(r"(^|[\r\n])(track|triangulate) ", stderr), stderr
        assert os.listdir(tmp_path / "cache") == [], os.listdir(tmp_path / "cache")
        assert os.listdir(tmp_path / "out") == [], os.listdir(tmp_path / "out")

    # The right size, 1 m beside the subject: tracked, then refused for its place (ratio 1.01
    # passes the size check; only CheckScanOnTracks can say it is not on the subject).
    scan = _sample_scan(tmp_path, "scan_moved.obj", shift=(1.0, 0.0, 0.0))
    code, stderr = run("--align", "none", "--frames", "0:3", out="m", cache="cm")
    assert code == 2, stderr
    assert re.search(r"(^|[\r\n])track ", stderr), stderr
    line = _error_line(stderr)
    found = re.match(r"meshcap: error: deformation: the scan is not on the subject: the "
                     r"trajectories at frame 0 lie a median ([0-9.]+) m from its surface", line)
    assert found and 0.7 < float(found.group(1)) < 1.0, line  # 0.858 measured
    assert "times the size" not in line and "millimetres" not in line, line


def test_frames_text_is_read_once_for_cli_and_batch():
    # meshcap.batch --frames reads its text with the CLI's own parser.
    assert _core.parse_frames("5:") == (5, None)
    assert _core.parse_frames(":3") == (0, 3)
    assert _core.parse_frames("2:9") == (2, 9)
    assert _core.parse_frames("") == (0, None)
    for bad in ("5", "1e1:4", "3:7x", "a:b"):
        with pytest.raises(ValueError, match=f"--frames '{bad}': expected a:b"):
            _core.parse_frames(bad)
    # An end of -1 is the parser's own "to the end": "0:-1" read as "0:" (a review).
    for bad in ("0:-1", "0:-5", "-2:4"):
        with pytest.raises(ValueError, match=f"--frames '{bad}': frames are numbered from 0"):
            _core.parse_frames(bad)


def test_a_file_written_through_a_link_has_its_abandoned_temporaries_removed(tmp_path):
    # The temporaries are beside the file the link names, so that is where a killed write's
    # stay: they were left there for good.
    cli = meshcap_cli()
    shared = tmp_path / "shared"
    shared.mkdir()
    os.symlink("shared/hull.ply", tmp_path / "hull.ply")
    dead = subprocess.Popen(["true"])
    dead.wait()
    left = shared / f".hull.ply.{dead.pid}.1.tmp"
    left.write_text("half")
    done = subprocess.run([cli, "hull", SAMPLE, "-o", str(tmp_path / "hull.ply"), "--voxel",
                           "0.05", "-q"], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert os.listdir(shared) == ["hull.ply"], os.listdir(shared)
    assert f"removed {left}" in done.stderr, done.stderr
    assert os.path.islink(tmp_path / "hull.ply")
