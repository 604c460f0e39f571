"""The deformation beyond the paper on the sample's own tracking run (the ctest fixture
report.sample_run writes it): the silhouette fit (`fit=True`, `meshcap run --fit 1`) and the
late tracks (`late_tracks`, on by default) must each raise the multi-view overlap and lower the
error against the ground truth; with the capture, deform_tracks reproduces the CLI's anim.pc2."""

import json
import os

import numpy as np
import pytest

from conftest import SAMPLE, SOURCE_DIR
from meshcap import _core
from meshcap.core import pc2

RUN = os.path.join(os.environ.get("MESHCAP_BUILD_DIR", os.path.join(SOURCE_DIR, "build")),
                   "report", "cesium_walk")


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


def test_with_the_capture_the_binding_reproduces_the_cli(run):
    cli = pc2.read(os.path.join(RUN, "anim.pc2"))[0]
    assert np.abs(_deform(run, capture=SAMPLE) - cli).max() < 1e-5
    # fit=True needs the capture's silhouettes; without a capture it is skipped.
    assert np.array_equal(_deform(run, fit=True, late_tracks=False),
                          _deform(run, late_tracks=False))


def _volume_change(run, vertices):
    V, F, tracks = run
    metrics = _core.measure_frames(SAMPLE, V, F, vertices, tracks["frames"])
    return float(np.mean([abs(m["volume_change"]) for m in metrics]))


def test_the_contour_fit_raises_the_overlap_and_keeps_the_volume(run):
    # The contour fit's own effect, on the paper's solve (the volume scale, on by default, would
    # restore the volume of both).
    paper_solve = dict(rigid_iterations=0, preserve_volume=False)
    plain = _deform(run, capture=SAMPLE, contour=False, **paper_solve)
    fitted = _deform(run, capture=SAMPLE, **paper_solve)
    plain_overlap, plain_error = _scores(run, plain)
    fitted_overlap, fitted_error = _scores(run, fitted)
    # Measured (same constraints): overlap 0.82 -> 0.90, volume change 6.4% -> 2.9%, mean vertex
    # error 2.25 -> 1.87 cm (two Brox warps, the association passes fitted to the hulls: 0.78 ->
    # 0.85, 9.3% -> 6.2%, 3.08 -> 2.86 cm). Flow on the whole image, constraints chosen once:
    # 0.66 -> 0.73, 8.1% -> 7.0%, 4.3 -> 4.06 cm; before guided matching and corners: 0.65 -> 0.72,
    # 10.6% -> 6.1%, 5.3 -> 5.05 cm.
    assert fitted_overlap > plain_overlap + 0.04, (plain_overlap, fitted_overlap)
    assert _volume_change(run, fitted) < 0.95 * _volume_change(run, plain)
    assert fitted_error < 1.02 * plain_error, (plain_error, fitted_error)
    # The defaults (rigid rounds, the volume scale found again after the contour fit, contour
    # track weight 0.5): the scan's volume in every frame at no more error (measured 1.87 ->
    # 1.79 cm; without the volume scale 1.75 cm, but volume change 1.4%).
    default = _deform(run, capture=SAMPLE)
    assert _volume_change(run, default) < 1e-3, _volume_change(run, default)
    assert _scores(run, default)[1] < 1.05 * fitted_error, (fitted_error, _scores(run, default))


def test_the_fit_raises_the_overlap_at_about_the_same_error(run):
    plain_overlap, plain_error = _scores(run, _deform(run, late_tracks=False))
    fit_overlap, fit_error = _scores(run, _deform(run, capture=SAMPLE, fit=True,
                                                  late_tracks=False, contour=False))
    # Measured: overlap 0.763 -> 0.784, mean vertex error 3.19 -> 3.30 cm (before the twist
    # damping 0.742 -> 0.772, 3.42 -> 3.46 cm). With earlier, worse tracks the fit also lowered
    # the error (two Brox warps: 3.79 -> 3.55 cm; the flow on the whole image and constraints
    # chosen once: 5.6 -> 4.8 cm); the better the solve, the less the hull has to correct.
    assert fit_overlap > plain_overlap + 0.015, (plain_overlap, fit_overlap)
    assert fit_error < 1.05 * plain_error, (plain_error, fit_error)


def test_late_tracks_drive_the_limbs(run):
    V, F, tracks = run
    paper = _deform(run, late_tracks=False)
    result = _core.deform_tracks(V, F, tracks["positions"], tracks["confidence"],
                                 tracks["frames"], capture=SAMPLE, contour=False)
    paper_overlap, paper_error = _scores(run, paper)
    late_overlap, late_error = _scores(run, result["vertices"])
    # Measured: mean vertex error 2.64 -> 2.26 cm (session 12: the tracks from silhouettes
    # carved with the off-axis sphere bound; 3.79 -> 3.08 cm, overlap 0.74 -> 0.78, before the
    # multi-view recovery and the twist damping; flow on the whole image, constraints chosen
    # once: 0.63 -> 0.66, 5.6 -> 4.3 cm; before guided matching and corners, with far fewer
    # tracks: 0.50 -> 0.65, 8.2 -> 5.3 cm).
    assert late_overlap > paper_overlap + 0.01, (paper_overlap, late_overlap)
    assert late_error < 0.9 * paper_error, (paper_error, late_error)
    chosen = np.array(result["tracks"])
    known = np.isfinite(tracks["positions"][0, chosen]).all(axis=1) & (
        tracks["confidence"][0, chosen] > 0)
    assert 5 <= result["late_constraints"] == np.count_nonzero(~known)
    references = result["reference_positions"]
    # A constraint known at frame 0 starts where it was tracked; a late one beside its vertex.
    assert np.abs(references[known] - tracks["positions"][0, chosen[known]]).max() < 1e-6
    offsets = np.linalg.norm(references[~known] - V[np.array(result["target_vertices"])[~known]],
                             axis=1)
    assert offsets.max() < 0.1, offsets


def test_constraints_chosen_over_time_follow_the_limbs_further(run):
    once = _deform(run, capture=SAMPLE, contour=False, select_over_time=False)
    over_time = _deform(run, capture=SAMPLE, contour=False)  # the default
    once_overlap, once_error = _scores(run, once)
    over_time_overlap, over_time_error = _scores(run, over_time)
    # Measured: overlap 0.72 -> 0.78, mean vertex error 3.85 -> 3.08 cm.
    assert over_time_overlap > once_overlap + 0.03, (once_overlap, over_time_overlap)
    assert over_time_error < 0.9 * once_error, (once_error, over_time_error)
