"""meshcap._core.track: hybrid 3D point tracking from Python (short frame ranges of the sample)."""
import math
import os
import tempfile

import numpy as np
import pytest

from conftest import SAMPLE

_core = pytest.importorskip("meshcap._core")


def test_track_returns_spec_arrays_and_reports_progress():
    seen = []

    def progress(p):
        seen.append((p["stage"], p["camera"], p["frame"], p["fraction"]))
        return True

    r = _core.track(SAMPLE, frames=(0, 4), progress=progress)
    F, N = r["confidence"].shape
    assert F == 4 and N >= 10
    assert r["positions"].dtype == np.float32 and r["positions"].shape == (F, N, 3)
    assert r["confidence"].dtype == np.float32
    assert r["frames"].dtype == np.int32 and list(r["frames"]) == [0, 1, 2, 3]
    assert r["selected"].dtype == np.bool_ and not r["selected"].any()
    known = r["confidence"] > 0
    assert np.array_equal(known, ~np.isnan(r["positions"][..., 0]))
    assert r["confidence"][known].min() >= 100.0  # default T_CONF [1/m]
    # Every position is inside the capture volume (the subject stands near the origin).
    p = r["positions"][known]
    assert np.abs(p[:, :2]).max() < 1.0 and p[:, 2].min() > -0.1 and p[:, 2].max() < 2.0
    assert {s[0] for s in seen} >= {"track forward", "track backward", "triangulate"}
    assert all(0.0 <= s[3] <= 1.0 for s in seen)
    assert r["cameras"].shape == (N, 2) and (r["cameras"][:, 0] < r["cameras"][:, 1]).all()


def test_guided_matching_with_corners_finds_more_correspondences():
    paper = _core.track(SAMPLE, frames=(0, 3), guided=False, corners=0, visibility_slack=0.0,
                        max_fb_error=1.0)
    dense = _core.track(SAMPLE, frames=(0, 3))  # the defaults: guided, corners, visibility
    # Measured on frames 0..2: keypoints 4,211 -> 10,270, correspondences 196 -> 822 (the guided
    # matching keeps most of the gain), trajectories 58 -> 182.
    assert dense["stats"]["features"] > 2 * paper["stats"]["features"]
    assert dense["stats"]["correspondences"] > 3 * paper["stats"]["correspondences"]
    assert dense["confidence"].shape[1] > 1.5 * paper["confidence"].shape[1]
    with pytest.raises(ValueError, match="^visibility_slack must be"):
        _core.track(SAMPLE, frames=(0, 3), visibility_slack=-1.0)
    with pytest.raises(ValueError, match="corners"):
        _core.track(SAMPLE, frames=(0, 3), corners=-1)


def test_callback_returning_false_cancels_and_the_cache_resumes():
    with tempfile.TemporaryDirectory() as cache:
        calls = []

        def stop_soon(p):
            calls.append(p["stage"])
            return len(calls) < 3

        with pytest.raises(_core.CancelledError):
            _core.track(SAMPLE, frames=(0, 4), cache_dir=cache, progress=stop_soon)
        assert os.path.exists(os.path.join(cache, "state.bin"))
        r = _core.track(SAMPLE, frames=(0, 4), cache_dir=cache)
        assert r["stats"]["resumed"]
        assert r["positions"].shape[0] == 4


def test_an_exception_in_the_callback_propagates():
    def broken(p):
        raise KeyError("from the callback")

    with pytest.raises(KeyError):
        _core.track(SAMPLE, frames=(0, 3), progress=broken)


def test_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="frame range"):
        _core.track(SAMPLE, frames=(0, 1000))
    with pytest.raises(ValueError, match="t_conf"):
        _core.track(SAMPLE, frames=(0, 3), t_conf=-1.0)
    with pytest.raises(ValueError, match="brox"):
        _core.track(SAMPLE, frames=(0, 3), flow="nonsense")
    with pytest.raises(ValueError):
        _core.track(os.path.join(SAMPLE, "does-not-exist"))
