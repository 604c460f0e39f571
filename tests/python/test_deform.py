"""The deformation bindings without Blender: scan I/O, measures, selection, LaplacianDeformer."""
import math
import os
import sys
import time

import numpy as np
import pytest

from meshcap import _core

from conftest import SAMPLE


def _cylinder(radius=0.15, height=1.7, segments=24, rings=34):
    """A closed, human-sized cylinder (outward faces)."""
    V, F = [], []
    for r in range(rings + 1):
        for s in range(segments):
            a = 2 * math.pi * s / segments
            V.append((radius * math.cos(a), radius * math.sin(a), height * r / rings))
    bottom, top = len(V), len(V) + 1
    V += [(0, 0, 0), (0, 0, height)]
    for r in range(rings):
        for s in range(segments):
            a, b = r * segments + s, r * segments + (s + 1) % segments
            F += [(a, b, b + segments), (a, b + segments, a + segments)]
    for s in range(segments):
        F += [(bottom, (s + 1) % segments, s),
              (top, rings * segments + s, rings * segments + (s + 1) % segments)]
    return np.array(V, dtype=np.float64), np.array(F, dtype=np.int32)


def _rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_rigid_motion_of_the_constraints_moves_the_mesh_rigidly_float32_in_and_out():
    V, F = _cylinder()
    conf = np.ones(len(V))
    tracks, targets = _core.select_constraints(V, conf, V, t_dist=0.2, seed=3)
    assert 15 <= len(targets) <= 60
    assert np.array_equal(tracks, targets)  # the points are the vertices themselves
    deformer = _core.LaplacianDeformer()
    deformer.precompute(V.astype(np.float32), F, list(targets))
    R, t = _rotation((0.3, -0.5, 0.8), math.radians(40)), np.array([0.4, -1.2, 0.25])
    P = (V[targets] @ R.T + t).astype(np.float32)
    out = deformer.solve(P, np.linspace(0.5, 2, len(targets)).astype(np.float32))
    assert out.dtype == np.float32 and out.shape == V.shape
    # float32 round trip of the input: ~1e-7 m; the solve itself is exact.
    assert np.abs(out - (V @ R.T + t)).max() < 1e-5
    # Identity reproduces the scan.
    same = deformer.solve(V[targets], np.ones(len(targets)))
    assert np.abs(same - V).max() < 1e-6


def test_sequence_solve_reports_progress_and_cancels():
    V, F = _cylinder()
    _, targets = _core.select_constraints(V, np.ones(len(V)), V, t_dist=0.3)
    deformer = _core.LaplacianDeformer(_core.DeformOptions())
    deformer.precompute(V, F, list(targets))
    P = np.repeat(V[targets][None], 3, axis=0)
    C = np.ones((3, len(targets)))
    seen = []
    frames = deformer.solve_sequence(P, C, progress=lambda p: seen.append(p["frame"]) or True)
    assert frames.shape == (3, len(V), 3)
    assert seen[:3] == [0, 1, 2]
    with pytest.raises(_core.CancelledError):
        deformer.solve_sequence(P, C, progress=lambda p: False)
    with pytest.raises(ValueError):
        deformer.solve(P[0][:2], C[0][:2])


def test_progress_callable_is_released_after_the_call():
    """The core copies its callback with the GIL released; the binding holds the callable
    behind one owner that drops it under the GIL: no reference is leaked or lost."""
    V, F = _cylinder()
    _, targets = _core.select_constraints(V, np.ones(len(V)), V, t_dist=0.3)
    deformer = _core.LaplacianDeformer(_core.DeformOptions())
    deformer.precompute(V, F, list(targets))
    P = np.repeat(V[targets][None], 3, axis=0)
    C = np.ones((3, len(targets)))

    def go_on(p):
        return True

    def stop(p):
        return False

    before = sys.getrefcount(go_on), sys.getrefcount(stop)
    for _ in range(5):
        deformer.solve_sequence(P, C, progress=go_on)
        with pytest.raises(_core.CancelledError):
            deformer.solve_sequence(P, C, progress=stop)
    assert (sys.getrefcount(go_on), sys.getrefcount(stop)) == before


def test_measures_and_mesh_io_round_trip(tmp_path):
    V, F = _cylinder()
    vol = _core.signed_volume(V, F)
    # The inscribed 24-gon prism: (n/2) r^2 sin(2 pi / n) h.
    assert vol == pytest.approx(12 * 0.15 ** 2 * math.sin(2 * math.pi / 24) * 1.7, rel=1e-12)
    m = _core.deform_metrics(V, V * 1.1, F)
    assert m["volume_change"] == pytest.approx(1.1 ** 3 - 1, rel=1e-12)
    assert m["triangle_quality"] == pytest.approx(_core.mean_triangle_quality(V, F))
    path = tmp_path / "c.ply"
    _core.write_mesh(path, V, F)
    back = _core.read_mesh(path)
    assert np.allclose(back["V"], V, atol=1e-6) and np.array_equal(back["F"], F)
    assert back["report"]["closed"] and back["report"]["components"] == 1


@pytest.mark.skipif(not os.path.exists(os.path.join(SAMPLE, "scan.obj")), reason="no sample")
def test_resolving_one_frame_of_the_sample_is_fast():
    mesh = _core.read_mesh(os.path.join(SAMPLE, "scan.obj"))
    V, F = mesh["V"], mesh["F"]
    _, targets = _core.select_constraints(V, np.ones(len(V)), V, t_dist=0.15)
    deformer = _core.LaplacianDeformer()
    deformer.precompute(V, F, list(targets))
    P = V[targets] + np.array([0.05, 0, 0])
    deformer.solve(P, np.ones(len(targets)))
    start = time.perf_counter()
    for _ in range(10):
        out = deformer.solve(P, np.ones(len(targets)))
    per_frame = (time.perf_counter() - start) / 10
    print(f"sample re-solve: {per_frame * 1e3:.2f} ms per frame, {len(targets)} constraints")
    assert np.abs(out - (V + [0.05, 0, 0])).max() < 1e-5
