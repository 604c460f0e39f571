"""Synthetic tracks on the sample scan with a known answer: the ground-truth surface of
blend_samples/cesium_walk at 400 scan vertices, 3 mm off it, with random confidences (used by
test_correct_frames.py and bench/blender_resolve_bench.py, so no tracking is needed)."""

import os

import numpy as np


def ground_truth(sample, frames):
    return np.load(os.path.join(sample, "ground_truth", "vertices.npy"))[:frames]


def make_tracks(truth, count=400, seed=7, corrupt=None, bad_frames=None, jump=(0.0, 0.12, 0.0)):
    """dict(positions, confidence, frames, selected) and the vertex of each track. Track
    `corrupt` jumps by `jump` [m] over capture frames bad_frames = (first, end)."""
    rng = np.random.default_rng(seed)
    F, V = truth.shape[:2]
    ids = np.sort(rng.choice(V, count, replace=False))
    offset = rng.normal(size=(count, 3)).astype(np.float32)
    offset *= 0.003 / np.linalg.norm(offset, axis=1, keepdims=True)
    positions = truth[:, ids] + offset[None]
    confidence = rng.uniform(100.0, 400.0, size=(F, count)).astype(np.float32)
    if corrupt is not None:
        positions[bad_frames[0]:bad_frames[1], corrupt] += np.float32(jump)
    return {"positions": positions.astype(np.float32), "confidence": confidence,
            "frames": np.arange(F, dtype=np.int32),
            "selected": np.zeros(count, dtype=bool)}, ids
