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
    p, c, _ = edits.held_tracks(positions, confidence, [1, 0], missing_weight=0.05)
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
    _, c, _ = edits.held_tracks(positions, confidence, [0, 1, 2], 0.05, references, 0.15)
    assert c[:, 0].tolist() == [100, 100, 0, 0]  # taken over by track 1
    assert c[:, 2].tolist() == [100, 5, 5, 5]  # nothing known near it: it holds
    assert c[:, 1].tolist() == [0, 200, 200, 200]  # before its start a late track has weight 0
    _, plain, _ = edits.held_tracks(positions, confidence, [0, 1, 2], 0.05)
    assert plain[:, 0].tolist() == [100, 100, 5, 5]


def test_a_late_track_has_weight_zero_at_its_first_known_position_before_it_starts():
    positions = np.full((4, 1, 3), np.nan, dtype=np.float32)
    positions[2:, 0] = [[1, 2, 3], [4, 5, 6]]
    confidence = np.array([[0], [0], [150], [250]], dtype=np.float32)
    p, c, hold = edits.held_tracks(positions, confidence, [0], missing_weight=0.05)
    assert p[:, 0].tolist() == [[1, 2, 3], [1, 2, 3], [1, 2, 3], [4, 5, 6]]
    assert c[:, 0].tolist() == [0, 0, 150, 250]
    # Where its component has no weight it holds at missing_weight times the confidence it has
    # first (while late), else last.
    assert hold[:, 0] == pytest.approx([7.5, 7.5, 7.5, 12.5])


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


# A scan of two loose parts (two spheres, as the robot of docs/second_subject.md is of many):
# each frame's re-solve of an unedited frame must be the bake's, also where every constraint
# on one part has weight 0 (late, or let go after a take-over), which the bake holds.

FRAMES = 6
MOTION = np.array([0.02, 0.0, 0.1])  # [m per frame] every tracked point moves by this


def _sphere(radius=0.3, rings=10, segments=16):
    """A closed UV sphere (outward faces): vertex 0 its top pole, the last its bottom one."""
    V = [(0.0, 0.0, radius)]
    for r in range(1, rings):
        t = math.pi * r / rings
        V += [(radius * math.sin(t) * math.cos(2 * math.pi * s / segments),
               radius * math.sin(t) * math.sin(2 * math.pi * s / segments),
               radius * math.cos(t)) for s in range(segments)]
    V.append((0.0, 0.0, -radius))

    def ring(r, s):
        return 1 + (r - 1) * segments + s % segments

    F = [(0, ring(1, s), ring(1, s + 1)) for s in range(segments)]
    for r in range(1, rings - 1):
        for s in range(segments):
            a, b, c, d = ring(r, s), ring(r, s + 1), ring(r + 1, s), ring(r + 1, s + 1)
            F += [(a, c, b), (b, c, d)]
    F += [(len(V) - 1, ring(rings - 1, s + 1), ring(rings - 1, s)) for s in range(segments)]
    return np.array(V), np.array(F, dtype=np.int32)


def _two_spheres(offset):
    """Sphere B's centre `offset` m along x from A's; (V, F, vertices of A)."""
    V, F = _sphere()
    return np.vstack([V, V + (offset, 0, 0)]), np.vstack([F, F + len(V)]), len(V)


def _spec_tracks(V, specs):
    """Trajectories on vertices (vertex, first, last row known), all moving by MOTION a row."""
    positions = np.full((FRAMES, len(specs), 3), np.nan, dtype=np.float32)
    confidence = np.zeros((FRAMES, len(specs)), dtype=np.float32)
    for j, (vertex, first, last) in enumerate(specs):
        for t in range(first, last + 1):
            positions[t, j] = V[vertex] + t * MOTION
            confidence[t, j] = 500.0
    return positions, confidence


def _bake_and_handles(V, F, positions, confidence):
    """The bake (meshcap._core.deform_tracks, as the add-on's Bake calls it) and its handles as
    the add-on reads them back (handles.read_state: constraints chosen over time)."""
    defaults = _core.defaults()
    bake = _core.deform_tracks(V, F, positions, confidence, np.arange(FRAMES, dtype=np.int32))
    chosen, references = list(bake["tracks"]), bake["reference_positions"]
    p, c, hold = edits.held_tracks(positions, confidence, chosen, defaults["missing_weight"],
                                   references, defaults["t_dist"], defaults["carry_radius"])
    handles = [edits.Handle(int(vertex), references[h], p[:, h].copy(), tracked=p[:, h],
                            confidence=c[:, h], hold=hold[:, h],
                            muted=np.zeros(FRAMES, dtype=bool))
               for h, vertex in enumerate(bake["target_vertices"])]
    return bake, handles


def _resolve(V, F, handles, row):
    """handles.solve_rows for one frame, without bpy, with the bake's deformer options."""
    defaults = _core.defaults()
    options = _core.DeformOptions()
    for name in ("weight", "rigid_iterations", "twist_planarity", "preserve_volume"):
        setattr(options, name, defaults[name])
    plan = edits.plan_frame(handles, row)
    deformer = _core.LaplacianDeformer(options)
    deformer.precompute(V, F, [handles[i].target_vertex for i in plan.handles],
                        np.array([handles[i].reference for i in plan.handles]))
    weights = edits.solve_weights(deformer, plan)
    return deformer, plan, deformer.solve_weighted(plan.positions, weights, plan.pinned.tolist())


def test_resolving_a_part_whose_tracks_all_start_late_holds_it_as_the_bake_did():
    V, F, n = _two_spheres(2.0)
    a_top, a_bottom, a_side, b_top, b_side = 0, n - 1, 41, n, n + 41
    positions, confidence = _spec_tracks(V, [(a_top, 0, 5), (a_bottom, 0, 5), (a_side, 0, 5),
                                             (b_top, 2, 5), (b_side, 2, 5)])
    bake, handles = _bake_and_handles(V, F, positions, confidence)
    assert sorted(bake["tracks"]) == [0, 1, 2, 3, 4] and bake["late_constraints"] == 2
    on_b = [h for h, vertex in enumerate(bake["target_vertices"]) if vertex >= n]
    for row in range(FRAMES):
        deformer, plan, again = _resolve(V, F, handles, row)
        if row < 2:
            # Without the bake's hold sphere B (no weighted point) leaves the solve undetermined.
            with pytest.raises(RuntimeError, match="no valid constraint point"):
                deformer.solve_weighted(plan.positions,
                                        deformer.weights(plan.positions, plan.confidence))
        assert np.abs(again - bake["vertices"][row]).max() < 1e-5, row
        # Sphere B's points hold their first tracked positions (row 2's, 0.2 m from the scan)
        # until they start; within 1 cm, as B turns a little (its rotations come from the tree
        # edges to A's points, which have not moved as far) against their low hold weight.
        for vertex in (b_top, b_side):
            np.testing.assert_allclose(again[vertex], V[vertex] + max(row, 2) * MOTION,
                                       atol=1e-2 if row < 2 else 1e-3, err_msg=str(row))
        np.testing.assert_allclose((again[:n] - V[:n]).mean(axis=0), row * MOTION, atol=2e-3)
    # Held at missing_weight (0.05) times the first confidence while late.
    assert [handles[h].hold[0] for h in on_b] == pytest.approx([25.0, 25.0])


def test_resolving_a_part_whose_points_all_let_go_is_carried_as_the_bake_did():
    # DeformToTracks.APartWhosePointsAllLetGoHoldsItsLastPosition: B's one track ends at row 2,
    # where a late track on A within T_DIST of it takes over, and it lets go.
    V, F, n = _two_spheres(0.65)
    b_near, a_near, a_far = n + int(np.argmin(V[n:, 0])), int(np.argmax(V[:n, 0])), 0
    assert np.linalg.norm(V[b_near] - V[a_near]) < _core.defaults()["t_dist"]
    positions, confidence = _spec_tracks(V, [(a_far, 0, 5), (b_near, 0, 2), (a_near, 1, 5)])
    bake, handles = _bake_and_handles(V, F, positions, confidence)
    b = list(bake["tracks"]).index(1)
    assert handles[b].confidence[3:].tolist() == [0, 0, 0]  # let go
    for row in range(FRAMES):
        deformer, plan, again = _resolve(V, F, handles, row)
        if row > 2:
            with pytest.raises(RuntimeError, match="no valid constraint point"):
                deformer.solve_weighted(plan.positions,
                                        deformer.weights(plan.positions, plan.confidence))
        assert np.abs(again - bake["vertices"][row]).max() < 1e-5, row
        # Carried on by A's motion (carry_radius), as DeformToTracks says.
        np.testing.assert_allclose(again[b_near], V[b_near] + row * MOTION, atol=1e-3,
                                   err_msg=str(row))


def test_muting_every_handle_of_a_part_bridges_it_to_its_neighbour_as_if_never_selected():
    V, F, n = _two_spheres(2.0)
    positions, confidence = _spec_tracks(V, [(0, 0, 5), (n - 1, 0, 5), (41, 0, 5),
                                             (n, 0, 5), (n + 41, 0, 5)])
    _, handles = _bake_and_handles(V, F, positions, confidence)
    for handle in handles:
        if handle.target_vertex >= n:
            handle.muted[4] = True
    # Sphere A's handles move it by 4 MOTION; B's handles are gone, so B follows A.
    _, plan, again = _resolve(V, F, handles, 4)
    assert all(handles[i].target_vertex < n for i in plan.handles)
    np.testing.assert_allclose((again[n:] - V[n:]).mean(axis=0), 4 * MOTION, atol=2e-3)
