"""meshcap.core.run_folder + meshcap._core.write_report: a bake written as a run folder gives
the report of its own numbers; ground-truth frames as the 'bake' give zero error."""

import json
import os

import numpy as np

from conftest import SAMPLE
from meshcap import _core
from meshcap.core import run_folder

FRAMES = [0, 5, 10]


def _truth_bake(tmp_path):
    mesh = _core.read_mesh(os.path.join(SAMPLE, "scan.obj"))
    V, F = mesh["V"], mesh["F"]
    truth = np.load(os.path.join(SAMPLE, "ground_truth", "vertices.npy"))
    frames = np.asarray(FRAMES, dtype=np.int32)
    vertices = truth[frames]
    ids = np.arange(0, len(V), 97)
    positions = vertices[:, ids].copy()
    positions[1, 0] = np.nan  # one unknown position
    confidence = np.full(positions.shape[:2], 150.0, dtype=np.float32)
    confidence[1, 0] = 0
    tracks = {"positions": positions, "confidence": confidence, "frames": frames,
              "selected": np.arange(len(ids)) % 3 == 0}
    metrics = _core.measure_frames(SAMPLE, truth[0].astype(np.float64), F, vertices, frames)
    out = run_folder.write_run_folder(str(tmp_path / "run"), SAMPLE, truth[0], F, vertices,
                                      tracks, metrics)
    return out, tracks, metrics, V


def test_run_folder_round_trips_through_numpy(tmp_path):
    out, tracks, metrics, V = _truth_bake(tmp_path)
    with np.load(os.path.join(out, "tracks.npz")) as data:
        np.testing.assert_array_equal(data["frames"], FRAMES)
        np.testing.assert_array_equal(data["selected"], tracks["selected"])
        assert data["positions"].dtype == np.float32
    with open(os.path.join(out, "anim.pc2"), "rb") as f:
        header = f.read(32)
        body = np.frombuffer(f.read(), "<f4")
    assert header[:12] == b"POINTCACHE2\0"
    points, samples = np.frombuffer(header[16:20], "<i4")[0], np.frombuffer(header[28:32], "<i4")[0]
    assert (points, samples) == (len(V), len(FRAMES))
    assert body.size == samples * points * 3
    with open(os.path.join(out, "metrics.json")) as f:
        written = json.load(f)
    assert written["features"] == tracks["positions"].shape[1]
    known = tracks["confidence"][tracks["confidence"] > 0]
    assert abs(written["mean_confidence"] - 150.0) < 1e-6 and known.size == written["features"] * 3 - 1
    assert abs(written["summary"]["overlap"] - np.mean([m["overlap"] for m in metrics])) < 1e-12


def test_report_of_ground_truth_frames_has_zero_error(tmp_path):
    out, tracks, metrics, _ = _truth_bake(tmp_path)
    result = _core.write_report(out)
    assert result["ground_truth"], result["note"]
    with open(result["path"]) as f:
        page = f.read()
    overlap = np.mean([m["overlap"] for m in metrics])
    assert f"<td>{100 * overlap:.1f}%</td>" in page
    assert page.count("<td>0.0 mm</td>") == 2  # mean and p95 vertex error
    assert f"<td>{tracks['positions'].shape[1]}</td>" in page
    assert page.count("data:image/jpeg;base64,") == 18  # 3 frames x 2 cameras x 3 pictures
    assert page.count("data:image/svg+xml;base64,") == 3


def test_report_of_a_folder_without_run_json_names_it(tmp_path):
    try:
        _core.write_report(str(tmp_path))
    except ValueError as error:
        assert "run.json" in str(error)
    else:
        raise AssertionError("no error for an empty folder")


def _set_options(out, options):
    path = os.path.join(out, "run.json")
    with open(path) as f:
        run = json.load(f)
    if options is None:
        run.pop("options", None)
    else:
        run["options"] = options
    with open(path, "w") as f:
        json.dump(run, f, indent=2)


def _settings_section(page):
    start = page.find("<h2>Settings</h2>")
    return "" if start < 0 else page[start:page.find("<h2>", start + 1)]


def test_report_lists_the_runs_options_thresholds_first(tmp_path):
    out, _, _, _ = _truth_bake(tmp_path)
    _set_options(out, {"weight": 10.0, "t-dist": 0.12, "flow": "fast", "t-match": 0.8,
                       "flow-set": {"alpha": 8.0, "sigma": 0.6}, "cache": ""})
    with open(_core.write_report(out)["path"]) as f:
        page = f.read()
    settings = _settings_section(page)
    # A changed setting names its default (this build's); one at its default does not.
    assert "<tr><td>t-dist (T_DIST)</td><td>0.12 <em>(default 0.15)</em></td></tr>" in settings, \
        settings
    assert "<tr><td>t-match (T_MATCH)</td><td>0.8</td></tr>" in settings
    assert "<tr><td>flow-set</td><td>alpha=8.0, sigma=0.6 <em>(default alpha=" in settings
    assert "<tr><td>cache</td><td>&quot;&quot;</td></tr>" in settings
    # The thresholds and the changed settings in the open table, the rest collapsed after them.
    assert settings.find("t-match") < settings.find("t-dist") < settings.find("flow-set") < \
        settings.find("<details>")
    assert "<summary>3 other settings, at their defaults</summary>" in settings
    assert settings.find("<details>") < settings.find("<td>weight</td>")
    assert "<title>MeshCap report: cesium_walk (T_DIST 0.12, flow fast)</title>" in page


def test_report_of_a_run_json_without_options_has_no_settings(tmp_path):
    out, _, _, _ = _truth_bake(tmp_path)
    _set_options(out, None)
    with open(_core.write_report(out)["path"]) as f:
        page = f.read()
    assert "<table class=\"summary\">" in page
    assert _settings_section(page) == "" and "T_DIST" not in page
    assert "<title>MeshCap report: cesium_walk</title>" in page
