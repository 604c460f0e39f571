"""meshcap.core.edits: what an artist's corrections make of each frame's constraints, without
Blender, and LaplacianDeformer.solve_weighted against solve."""

import math

import numpy as np
import pytest

from meshcap import _core
from meshcap.core import edits


def _handles(F=10, H=3):
    rng = np.random.default_rng(3)
    tracked = rng.normal(size=(F, H, 3))
    confidence = rng.uniform(100, 300, size=(F, H))
    return [edits.Handle(h, tracked[0, h], tracked[:, h].copy(), tracked=tracked[:, h],
                         confidence=confidence[:, h], muted=np.zeros(F, dtype=bool))
            for h in range(H)]


def test_held_tracks_hold_the_last_known_position_with_reduced_confidence():
    positions = np.zeros((4, 2, 3), dtype=np.float32)
    positions[:, 0, 0] = [1, 2, 3, 4]
    positions[:, 1, 0] = [5, 6, 7, 8]
    positions[1:3, 1] = np.nan
    confidence = np.array([[100, 200], [100, 0], [100, 0], [100, 300]], dtype=np.float32)
    p, c = edits.held_tracks(positions, confidence, [1, 0], missing_weight=0.05)
    assert p[:, 0, 0].tolist() == [5, 5, 5, 8]
    assert p[:, 1, 0].tolist() == [1, 2, 3, 4]
    assert c[:, 0].tolist() == [200, 10, 10, 300]


def test_a_held_track_lets_go_when_a_known_one_within_t_dist_takes_over():
    # Track 0 ends after row 1; track 1 (0.1 m away) is known from row 1; track 2 is 1 m away.
    positions = np.zeros((4, 3, 3), dtype=np.float32)
    confidence = np.array([[100, 0, 100], [100, 200, 0], [0, 200, 0], [0, 200, 0]],
                          dtype=np.float32)
    positions[confidence == 0] = np.nan
    references = [[0, 0, 0], [0.1, 0, 0], [1, 0, 0]]
    _, c = edits.held_tracks(positions, confidence, [0, 1, 2], 0.05, references, 0.15)
    assert c[:, 0].tolist() == [100, 100, 0, 0]  # taken over by track 1
    assert c[:, 2].tolist() == [100, 5, 5, 5]  # nothing known near it: it holds
    assert c[:, 1].tolist() == [0, 200, 200, 200]  # before its start a late track has weight 0
    _, plain = edits.held_tracks(positions, confidence, [0, 1, 2], 0.05)
    assert plain[:, 0].tolist() == [100, 100, 5, 5]


def test_a_late_track_has_weight_zero_at_its_first_known_position_before_it_starts():
    positions = np.full((4, 1, 3), np.nan, dtype=np.float32)
    positions[2:, 0] = [[1, 2, 3], [4, 5, 6]]
    confidence = np.array([[0], [0], [150], [250]], dtype=np.float32)
    p, c = edits.held_tracks(positions, confidence, [0], missing_weight=0.05)
    assert p[:, 0].tolist() == [[1, 2, 3], [1, 2, 3], [1, 2, 3], [4, 5, 6]]
    assert c[:, 0].tolist() == [0, 0, 150, 250]


def test_unedited_frame_plans_the_bake_and_an_edit_pins_with_the_edit_weight():
    handles = _handles()
    plan = edits.plan_frame(handles, 4)
    assert plan.handles == [0, 1, 2]
    assert np.array_equal(plan.positions, np.stack([h.tracked[4] for h in handles]))
    assert np.isnan(plan.weights).all() and not plan.pinned.any()
    handles[1].animated[4] += (0.05, 0, 0)
    plan = edits.plan_frame(handles, 4)
    assert plan.pinned.tolist() == [False, True, False]
    bake = np.array([8.0, 10.0, 12.0])
    # Fully confident: the frame's largest bake weight.
    assert edits.final_weights(plan, bake, edits.edit_weight(bake)).tolist() == [8, 12, 12]
    assert edits.final_weights(plan, bake, edits.edit_weight(bake, 500.0)).tolist() == [8, 500, 12]
    np.testing.assert_array_equal(plan.positions[1], handles[1].animated[4])
    # The edit keeps its tracked confidence in the mean: the other weights stay the bake's.
    assert plan.confidence[1] == handles[1].confidence[4]
    assert edits.edited_rows(handles).tolist() == [r == 4 for r in range(10)]


def test_muted_handle_leaves_the_constraint_set():
    handles = _handles()
    handles[0].muted[2:5] = True
    assert edits.plan_frame(handles, 3).handles == [1, 2]
    assert edits.plan_frame(handles, 5).handles == [0, 1, 2]
    keys = {edits.constraint_key(handles, edits.plan_frame(handles, r)) for r in range(10)}
    assert len(keys) == 2  # two factorisations: with and without the muted handle


def test_blend_window_raised_cosine_falloff():
    handles = _handles()
    delta = np.array([0.0, 0.1, 0.0])
    handles[2].animated[5] += delta
    window = 2
    shifts = []
    for row in range(10):
        plan = edits.plan_frame(handles, row, window=window)
        shifts.append(float(np.linalg.norm(plan.positions[2] - handles[2].tracked[row])))
    expected = [0, 0, 0, 0.1 * 0.25, 0.1 * 0.75, 0.1, 0.1 * 0.75, 0.1 * 0.25, 0, 0]
    np.testing.assert_allclose(shifts, expected, atol=1e-12)
    plan = edits.plan_frame(handles, 4, window=window)
    w = edits.final_weights(plan, np.full(3, 10.0), 100.0)
    assert w[0] == 10.0 and w[2] == pytest.approx(10.0 + 0.75 * 90.0)
    assert edits.edited_rows(handles, window).tolist() == [3 <= r <= 7 for r in range(10)]


def test_gaps_are_rebuilt_linearly_from_their_neighbours():
    values = np.arange(8, dtype=float)[:, None] * np.array([[1.0, 2.0]])
    values[3:6] = 99.0
    bad = np.zeros(8, dtype=bool)
    bad[3:6] = True
    out = edits.interpolate_gaps(values, bad)
    np.testing.assert_allclose(out[:, 0], np.arange(8))
    bad[:] = False
    bad[6:] = True
    assert edits.interpolate_gaps(values, bad)[7, 0] == values[5, 0]  # held at the end
    assert edits.smooth_falloff(0, 3) == 1.0 and edits.smooth_falloff(4, 3) == 0.0
    assert edits.smooth_falloff(2, 3) == pytest.approx(0.5 * (1 + math.cos(math.pi / 2)))
    with pytest.raises(ValueError, match="every frame"):
        edits.interpolate_gaps(values, np.ones(8, dtype=bool))


def _grid(n=12):
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    V = np.stack([x.ravel(), y.ravel(), 0.1 * np.sin(3 * x.ravel())], axis=1)
    F = []
    for i in range(n - 1):
        for j in range(n - 1):
            a = i * n + j
            F += [(a, a + 1, a + n), (a + 1, a + n + 1, a + n)]
    return V, np.array(F, dtype=np.int32)


def test_solve_weighted_equals_solve_with_its_weights_and_pinned_vertices_land_exactly():
    V, F = _grid()
    targets = [0, 11, 65, 132, 143]
    reference = V[targets] + 0.004  # tracks a few mm off their vertices
    deformer = _core.LaplacianDeformer()
    deformer.precompute(V, F, targets, reference)
    positions = reference + np.array([0.0, 0.0, 0.1]) * np.arange(5)[:, None] / 4
    confidence = np.array([100.0, 200.0, 150.0, 300.0, 250.0])
    weights = deformer.weights(positions, confidence)
    np.testing.assert_allclose(weights, 10 * confidence / confidence.mean(), rtol=1e-12)
    assert np.array_equal(deformer.solve(positions, confidence),
                          deformer.solve_weighted(positions, weights))
    moved = positions.copy()
    moved[2] += (0.0, 0.05, 0.0)
    pinned = [False, False, True, False, False]
    weights[2] = 1000.0
    out = deformer.solve_weighted(moved, weights, pinned)
    assert np.linalg.norm(out[65] - moved[2]) < 1e-3
    with pytest.raises(ValueError, match="pinned"):
        deformer.solve_weighted(moved, weights, [True])
