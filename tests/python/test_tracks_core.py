"""meshcap.core.tracks: holding unknown positions, colours and summaries, without Blender."""

import numpy as np
import pytest

from meshcap.core import tracks


def _tracks():
    nan = np.nan
    positions = np.array([
        [[nan, nan, nan], [0, 0, 0], [nan, nan, nan]],
        [[1, 1, 1], [0, 0, 1], [nan, nan, nan]],
        [[nan, nan, nan], [0, 0, 2], [nan, nan, nan]],
        [[3, 3, 3], [nan, nan, nan], [nan, nan, nan]],
    ], dtype=np.float32)
    confidence = np.where(np.isfinite(positions).all(axis=2), 150.0, 0.0).astype(np.float32)
    return {"positions": positions, "confidence": confidence,
            "frames": np.arange(4, dtype=np.int32), "selected": np.array([True, False, False])}


def test_unknown_positions_hold_the_nearest_known_one():
    held, known = tracks.held_positions(_tracks()["positions"])
    np.testing.assert_array_equal(held[:, 0, 0], [1, 1, 1, 3])  # before its first: the first
    np.testing.assert_array_equal(held[:, 1, 2], [0, 1, 2, 2])  # after its last: the last
    np.testing.assert_array_equal(held[:, 2], np.zeros((4, 3)))  # never known: origin
    assert known.sum() == 5


def test_colours_run_from_red_to_green_and_hide_unknown_points():
    rgba = tracks.confidence_colours([100.0, 250.0, 400.0, 0.0], [True, True, True, False],
                                     t_conf=100.0)
    np.testing.assert_allclose(rgba[0, :2], [1.0, 0.0])
    np.testing.assert_allclose(rgba[1, :2], [0.5, 0.5])
    np.testing.assert_allclose(rgba[2, :2], [0.0, 1.0])
    assert rgba[3, 3] == 0.0


def test_summary_and_validation():
    t = _tracks()
    s = tracks.summary(t)
    assert s == {"trajectories": 3, "selected": 1, "frames": 4, "mean_confidence": 150.0,
                 "coverage": pytest.approx(5 / 12)}
    t["selected"] = np.array([True])
    with pytest.raises(ValueError, match="shapes disagree"):
        tracks.validate(t)
