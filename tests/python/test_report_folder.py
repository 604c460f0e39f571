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
