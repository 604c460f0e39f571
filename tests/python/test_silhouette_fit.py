"""The silhouette fit (`fit=True`, `meshcap run --fit 1`) on the sample's own tracking run (the
ctest fixture report.sample_run writes it): it must raise the multi-view overlap and lower the
error against the ground truth, and without it deform_tracks reproduces the CLI's anim.pc2."""

import json
import os

import numpy as np
import pytest

from conftest import SAMPLE, SOURCE_DIR
from meshcap import _core

RUN = os.path.join(os.environ.get("MESHCAP_BUILD_DIR", os.path.join(SOURCE_DIR, "build")),
                   "report", "cesium_walk")


def _read_pc2(path):
    raw = open(path, "rb").read()
    vertices, samples = np.frombuffer(raw[16:20], "<i4")[0], np.frombuffer(raw[28:32], "<i4")[0]
    return np.frombuffer(raw[32:], "<f4").reshape(samples, vertices, 3)


@pytest.fixture(scope="module")
def run():
    if not os.path.isfile(os.path.join(RUN, "anim.pc2")):
        pytest.fail(f"{RUN}: no run of the sample (ctest fixture report.sample_run)")
    mesh = _core.read_mesh(os.path.join(SAMPLE, "scan.obj"))
    alignment = json.load(open(os.path.join(RUN, "run.json")))["alignment"]
    V = mesh["V"].astype(np.float32).astype(np.float64)  # as the CLI rounds the scan
    V = V @ np.array(alignment["R"]).T + np.array(alignment["t"])
    tracks = np.load(os.path.join(RUN, "tracks.npz"))
    return V, mesh["F"], tracks


def _deform(run, **options):
    V, F, tracks = run
    return _core.deform_tracks(V, F, tracks["positions"], tracks["confidence"], tracks["frames"],
                               **options)["vertices"]


def _scores(run, vertices):
    V, F, tracks = run
    frames = tracks["frames"]
    truth = np.load(os.path.join(SAMPLE, "ground_truth", "vertices.npy"))[frames]
    metrics = _core.measure_frames(SAMPLE, V, F, vertices, frames)
    return (np.mean([m["overlap"] for m in metrics]),
            float(np.linalg.norm(vertices - truth, axis=2).mean()))


def test_without_the_fit_the_binding_reproduces_the_cli(run):
    assert np.abs(_deform(run) - _read_pc2(os.path.join(RUN, "anim.pc2"))).max() < 1e-5
    # fit=True needs the capture's silhouettes; without a capture it is skipped.
    assert np.array_equal(_deform(run, fit=True), _deform(run))


def test_the_fit_raises_the_overlap_and_lowers_the_error(run):
    plain_overlap, plain_error = _scores(run, _deform(run))
    fit_overlap, fit_error = _scores(run, _deform(run, capture=SAMPLE, fit=True))
    # Measured: overlap 0.42 -> 0.69, mean vertex error 9.7 -> 6.3 cm.
    assert fit_overlap > plain_overlap + 0.15, (plain_overlap, fit_overlap)
    assert fit_error < 0.8 * plain_error, (plain_error, fit_error)
