"""meshcap._core pipeline stages without Blender: options by keyword, deform_tracks on ground
truth tracks of the sample."""

import os

import numpy as np
import pytest

from conftest import SAMPLE
from meshcap import _core


def _scan():
    mesh = _core.read_mesh(os.path.join(SAMPLE, "scan.obj"))
    return mesh["V"], mesh["F"]


def _truth_tracks(vertex_ids, frames):
    truth = np.load(os.path.join(SAMPLE, "ground_truth", "vertices.npy"))
    positions = truth[frames][:, vertex_ids].astype(np.float32)
    confidence = np.full(positions.shape[:2], 200.0, dtype=np.float32)
    return positions, confidence, np.asarray(frames, dtype=np.int32)


def test_unknown_option_is_a_value_error():
    V, F = _scan()
    positions, confidence, frames = _truth_tracks([0, 1, 2], [0])
    with pytest.raises(ValueError, match="unknown option 't_dits'"):
        _core.deform_tracks(V, F, positions, confidence, frames, t_dits=0.1)
    with pytest.raises(ValueError, match="align 'sideways'"):
        _core.deform_tracks(V, F, positions, confidence, frames, align="sideways")


def test_static_tracks_reproduce_the_scan():
    V, F = _scan()
    ids = np.arange(0, len(V), 40)
    positions, confidence, frames = _truth_tracks(ids, [0, 0, 0])
    result = _core.deform_tracks(V, F, positions, confidence, frames, t_dist=0.15)
    assert result["vertices"].shape == (3, len(V), 3)
    assert result["vertices"].dtype == np.float32
    assert 15 <= len(result["tracks"]) <= 80
    assert result["selected"].sum() == len(result["tracks"])
    assert np.abs(result["vertices"] - V[None].astype(np.float32)).max() < 1e-4


def test_ground_truth_tracks_move_the_scan_close_to_the_truth():
    V, F = _scan()
    ids = np.arange(0, len(V), 15)
    frames = list(range(0, 24, 4))
    positions, confidence, frame_array = _truth_tracks(ids, frames)
    result = _core.deform_tracks(V, F, positions, confidence, frame_array, t_dist=0.12)
    truth = np.load(os.path.join(SAMPLE, "ground_truth", "vertices.npy"))[frames]
    error = np.linalg.norm(result["vertices"] - truth, axis=2)
    print("mean per-vertex error with ground-truth tracks [m]:", error.mean(axis=1), error.mean())
    # Measured in session 13: 0 at the reference frame, 3.1-7.4 mm after (mean 4.9); the pipeline
    # with its own tracks reaches 13.5 mm on the sample.
    assert error.mean() < 0.008
    assert error.mean(axis=1).max() < 0.012


def test_progress_can_cancel():
    V, F = _scan()
    positions, confidence, frames = _truth_tracks(np.arange(0, len(V), 40), [0, 4, 8, 12])
    with pytest.raises(_core.CancelledError):
        _core.deform_tracks(V, F, positions, confidence, frames,
                            progress=lambda p: p["fraction"] < 0.5)
