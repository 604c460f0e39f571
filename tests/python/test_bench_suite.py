"""The benchmark suite's arithmetic and inputs, without timing anything: growth fits, the summary's
met/missed decisions, and the scaled captures of meshcap_bench_capture (ping-pong order,
calibration scaled with the frames, camera subsets)."""

import json
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

from conftest import SAMPLE, SOURCE_DIR

sys.path.insert(0, os.path.join(SOURCE_DIR, "bench"))
import suite  # noqa: E402

BUILD_DIR = os.environ.get("MESHCAP_BUILD_DIR", os.path.join(SOURCE_DIR, "build"))
TOOL = os.path.join(BUILD_DIR, "bench", "meshcap_bench_capture")


def test_growth_of_a_power_law_is_its_exponent():
    sizes = [50, 100, 200]
    linear = suite.fit_growth(sizes, [3.0 * n for n in sizes])
    assert linear["slope"] == pytest.approx(1.0)
    assert linear["per_doubling"] == pytest.approx(2.0)
    quadratic = suite.fit_growth(sizes, [0.01 * n * n for n in sizes])
    assert quadratic["slope"] == pytest.approx(2.0)
    assert quadratic["per_doubling"] == pytest.approx(4.0)
    assert suite.growth_words(linear["slope"]) == "linear"
    assert suite.growth_words(quadratic["slope"]) == "super-linear"
    # 10k, 50k, 200k triangles with t ~ n^1.2: not evenly spaced, still exact.
    assert suite.fit_growth([1e4, 5e4, 2e5], [n ** 1.2 for n in (1e4, 5e4, 2e5)])["slope"] == \
        pytest.approx(1.2)


def test_memory_line_separates_base_and_per_unit_cost():
    fit = suite.fit_line([4, 6, 8], [400 + 25 * c for c in (4, 6, 8)])
    assert fit["intercept"] == pytest.approx(400)
    assert fit["rate"] == pytest.approx(25)
    assert suite.fit_growth([1], [2])["slope"] is None


def _results(brox_aepe, fast_seconds, fps, blender_fps, overlap):
    return {
        "flow": {"mean": {
            "brox": {"aepe": brox_aepe, "seconds": 0.30},
            "fast": {"aepe": 0.22, "seconds": fast_seconds},
            "deepflow": {"aepe": 0.164, "seconds": 1.38},
            "dis": {"aepe": 0.27, "seconds": 0.02},
            "farneback": {"aepe": 0.83, "seconds": 0.04}}},
        "blender": {"triangles": 112128, "anchors": 50, "meshcap_fps": fps,
                    "blender_fps": blender_fps},
        "accuracy": {"capture": "blend_samples/cesium_walk", "frames": 24, "features": 170,
                     "constraints": 16, "mean_confidence": 400.0, "overlap": overlap,
                     "volume_change": 0.01, "triangle_quality": 0.5,
                     "triangle_quality_change": 0.015, "scan_triangle_quality": 0.49,
                     "vertex_error": {"mean": 0.08, "p95": 0.2, "max": 0.3},
                     "all_tracks": {"count": 500, "mean": 0.01, "median": 0.0066,
                                    "p95": 0.032, "max": 0.1}},
    }


def test_summary_decides_met_and_missed_from_the_targets():
    rows = suite.summary_rows(_results(brox_aepe=0.152, fast_seconds=0.064, fps=75.0,
                                       blender_fps=6.9, overlap=0.951))
    by_name = {r["figure"]: r for r in rows}
    brox = by_name["flow brox: mean AEPE, 4 Middlebury pairs"]
    assert brox["met"] is True and brox["ratio"] == pytest.approx(0.152 / 0.164)
    assert by_name["flow brox: s per pair"]["met"] is True  # 0.30 <= 0.5 x 1.38
    fast = by_name["flow fast: s per pair"]
    assert fast["met"] is False  # 0.30 / 0.064 = 4.7x, not 10x
    assert fast["ratio"] == pytest.approx(0.064 / 0.02)
    blender = next(r for r in rows if r["figure"].startswith("deformation in Blender"))
    assert blender["ratio"] == pytest.approx(75.0 / 6.9) and blender["met"] is True
    assert by_name["sample: multi-view overlap (OVLP)"]["met"] is True
    assert by_name["sample: triangle quality change (QLT)"]["met"] is True  # 0.015, not 0.5
    assert by_name["sample: trajectories (FEAT)"]["met"] is False
    assert by_name["sample: mean vertex error"]["met"] is False
    assert by_name["sample: track error, p95"]["met"] is False  # 3.2 cm > 3 cm
    median = next(r for r in rows if r["figure"].startswith("sample: track error, median"))
    assert median["met"] is True

    missed = suite.summary_rows(_results(brox_aepe=0.2, fast_seconds=0.02, fps=50.0,
                                         blender_fps=6.9, overlap=0.94))
    by_name = {r["figure"]: r for r in missed}
    assert by_name["flow brox: mean AEPE, 4 Middlebury pairs"]["met"] is False
    assert by_name["flow fast: s per pair"]["met"] is True  # 10x
    assert by_name["sample: multi-view overlap (OVLP)"]["met"] is False
    assert next(r for r in missed if r["figure"].startswith("deformation in Blender"))["met"] \
        is False  # 7.2x


def test_markdown_tables_have_a_line_per_row():
    rows = suite.summary_rows(_results(0.152, 0.064, 75.0, 6.9, 0.951))
    table = suite.summary_markdown(rows).strip().split("\n")
    assert len(table) == 2 + len(rows)
    assert all(line.count("|") == 7 for line in table)
    assert "| missed |" in table[2 + [r["met"] for r in rows].index(False)]
    table1 = suite.table1_markdown(_results(0.152, 0.064, 75.0, 6.9, 0.951)["accuracy"])
    assert len(table1.strip().split("\n")) == 2 + 5 + 1
    assert "| 95.1% | 1.0% | 0.015 | 8.00 / 20.00 cm |" in table1


def _jpeg_size(path):
    data = open(path, "rb").read()
    i = 2
    while i < len(data):
        marker, length = data[i + 1], struct.unpack(">H", data[i + 2:i + 4])[0]
        if marker in (0xC0, 0xC1, 0xC2):
            height, width = struct.unpack(">HH", data[i + 5:i + 9])
            return width, height
        i += 2 + length
    raise AssertionError(f"{path}: no JPEG frame header")


def _project(camera, point):
    x = np.array(camera["R"]) @ point + np.array(camera["t"])
    u = np.array(camera["K"]) @ (x / x[2])
    return u[:2]


@pytest.mark.skipif(not os.path.exists(TOOL), reason="benchmarks not built")
def test_scaled_capture_ping_pongs_and_scales_the_calibration(tmp_path):
    out = tmp_path / "capture"
    subprocess.run([TOOL, SAMPLE, str(out), "--size", "200", "--frames", "50",
                    "--cameras", "4,0"], check=True, capture_output=True)
    calibration = json.load(open(out / "calibration.json"))
    source = json.load(open(os.path.join(SAMPLE, "calibration.json")))
    assert [c["name"] for c in calibration["cameras"]] == ["cam04", "cam00"]
    assert sorted(os.listdir(out / "cameras")) == ["cam00", "cam04"]
    frames = sorted(os.listdir(out / "cameras" / "cam00"))
    assert len(frames) == 50 and frames[-1] == "000049.jpg"
    assert _jpeg_size(out / "cameras" / "cam00" / "000037.jpg") == (200, 200)
    assert os.path.exists(out / "backgrounds" / "cam04.png")
    assert os.path.exists(out / "scan.obj")
    assert not os.path.exists(out / "ground_truth")

    def frame(i):
        return open(out / "cameras" / "cam04" / f"{i:06d}.jpg", "rb").read()

    # 24 source frames: 0..23, then 22..0 (frames 24..46), then 1.. again.
    assert frame(24) == frame(22) and frame(30) == frame(16) and frame(46) == frame(0)
    assert frame(47) == frame(1)
    assert frame(23) != frame(22) and frame(16) != frame(15)

    # A world point lands where the resized image shows it: x' = s (x + 0.5) - 0.5.
    s = 200 / 320
    for scaled, original in ((calibration["cameras"][0], source["cameras"][4]),
                             (calibration["cameras"][1], source["cameras"][0])):
        assert scaled["width"] == scaled["height"] == 200
        for point in ([0.0, 0.0, 1.0], [0.3, -0.2, 1.5]):
            expected = s * (_project(original, np.array(point)) + 0.5) - 0.5
            np.testing.assert_allclose(_project(scaled, np.array(point)), expected, atol=1e-9)


@pytest.mark.skipif(not os.path.exists(TOOL), reason="benchmarks not built")
def test_scaled_capture_names_a_bad_camera(tmp_path):
    result = subprocess.run([TOOL, SAMPLE, str(tmp_path / "c"), "--cameras", "0,9"],
                            capture_output=True, text=True)
    assert result.returncode == 2
    assert "camera index 9" in result.stderr and "8 cameras" in result.stderr
    result = subprocess.run([TOOL, SAMPLE, str(tmp_path / "c"), "--cameras", "0,x"],
                            capture_output=True, text=True)
    assert result.returncode == 2 and "0,x" in result.stderr

