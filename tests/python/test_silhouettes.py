"""The multi-view recovery through the Python binding, on the sample: at frame 12 the soles of
the lifted foot, grey from the floor's bounce, are missed by colour in the cameras behind it
(cam04 most); the other cameras' visual hull brings them back."""

import os
import sys

import numpy as np
import pytest

from conftest import SAMPLE, SOURCE_DIR
from meshcap import _core

sys.path.insert(0, os.path.join(SOURCE_DIR, "scripts", "track_truth"))
from png import read_png  # noqa: E402


def truth(camera, frame):
    mask = read_png(os.path.join(SAMPLE, "ground_truth", "masks", camera, "%06d.png" % frame))
    return (mask > 127).astype(np.uint8) * 255


def test_recovery_adds_the_soles_and_no_camera_gets_worse():
    capture = _core.open_capture(SAMPLE)
    colour_only = _core.SilhouetteOptions()
    colour_only.multiview_depth = 0
    recovered = _core.SilhouetteExtractor(capture)
    colour = _core.SilhouetteExtractor(capture, colour_only)
    gains = {}
    for camera in [c.name for c in capture.cameras]:
        with_recovery, without = recovered.compute(camera, 12), colour.compute(camera, 12)
        # Only adds: what colour found stays.
        assert not np.any((without > 0) & (with_recovery == 0)), camera
        gains[camera] = (_core.mask_iou(with_recovery, truth(camera, 12)) -
                         _core.mask_iou(without, truth(camera, 12)))
        assert gains[camera] >= -0.001, (camera, gains[camera])
    # Measured: cam04 0.912 -> 0.930 (190 pixels added), cam00 0.945 -> 0.954 (122).
    assert gains["cam04"] > 0.012, gains
    assert gains["cam00"] > 0.005, gains


def test_the_keyword_reaches_the_silhouette_options_of_track_and_deform_tracks():
    assert _core.defaults()["recover_depth"] == _core.SilhouetteOptions().multiview_depth == 0.04
    assert _core.defaults()["recover_band"] == _core.SilhouetteOptions().multiview_band == 0.2
    # A negative depth is refused by SilhouetteOptions.Check (the message names the keyword), so
    # the keyword got there.
    with pytest.raises(ValueError, match="^recover_depth must be"):
        _core.track(SAMPLE, recover_depth=-1, frames=(0, 2))
    V, F = np.zeros((3, 3)), np.array([[0, 1, 2]], np.int32)
    tracks = (np.zeros((1, 1, 3), np.float32), np.ones((1, 1), np.float32), np.array([0], np.int32))
    with pytest.raises(ValueError, match="^recover_band must be"):
        _core.deform_tracks(V, F, *tracks, recover_band=0)


def test_measure_frames_measures_against_the_runs_recovery_setting():
    """Evaluate in Blender measures a bake against the silhouettes its run used: the true mesh
    at frame 12 overlaps the recovered silhouettes better where the soles came back (cam04)."""
    mesh = _core.read_mesh(os.path.join(SAMPLE, "scan.obj"))
    truth_vertices = np.load(os.path.join(SAMPLE, "ground_truth", "vertices.npy"))
    frames = np.array([12], np.int32)
    measure = lambda **keys: _core.measure_frames(  # noqa: E731
        SAMPLE, mesh["V"], mesh["F"], truth_vertices[frames], frames, **keys)[0]
    cam04 = [c.name for c in _core.open_capture(SAMPLE).cameras].index("cam04")
    recovered, colour = measure(), measure(recover_depth=0)
    assert measure(recover_depth=0.04)["overlap"] == recovered["overlap"]
    gain = recovered["overlap_per_camera"][cam04] - colour["overlap_per_camera"][cam04]
    assert gain > 0.012, gain  # measured 0.020 (cam00 0.0095; overall 0.928 -> 0.932)
    with pytest.raises(ValueError, match="^recover_depth must be"):
        measure(recover_depth=-1)
