"""Tracking results (tracks.npz, SPEC section 3) as arrays the Blender layer can store and show,
without bpy."""

import numpy as np


def load_npz(path):
    """tracks.npz -> dict of positions [F, N, 3], confidence [F, N], frames [F], selected [N]."""
    with np.load(path) as data:
        tracks = {key: data[key] for key in ("positions", "confidence", "frames", "selected")}
    validate(tracks, path)
    return tracks


def validate(tracks, source="tracks"):
    positions, confidence = tracks["positions"], tracks["confidence"]
    frames, selected = tracks["frames"], tracks["selected"]
    if positions.ndim != 3 or positions.shape[2] != 3:
        raise ValueError(f"{source}: positions must be [F, N, 3], got {positions.shape}")
    F, N = positions.shape[:2]
    if confidence.shape != (F, N) or frames.shape != (F,) or selected.shape != (N,):
        raise ValueError(f"{source}: shapes disagree: positions {positions.shape}, confidence "
                         f"{confidence.shape}, frames {frames.shape}, selected {selected.shape}")


def held_positions(positions):
    """Fills unknown (NaN) positions with the nearest known one in time (the last before, or the
    first after), so a point cloud can show every track at every frame. Tracks never known stay
    at the origin. Returns float32 [F, N, 3] and the known mask [F, N]."""
    positions = np.asarray(positions, dtype=np.float32)
    known = np.isfinite(positions).all(axis=2)
    out = positions.copy()
    F, N = known.shape
    index = np.where(known, np.arange(F)[:, None], -1)
    last = np.maximum.accumulate(index, axis=0)                       # last known at or before
    rev = np.where(known, np.arange(F)[:, None], F)[::-1]
    first_after = np.minimum.accumulate(rev, axis=0)[::-1]            # first known at or after
    source = np.where(last >= 0, last, first_after)
    never = source >= F
    source = np.clip(source, 0, F - 1)
    out = positions[source, np.arange(N)[None, :]]
    out[never] = 0.0
    return out.astype(np.float32), known


UNKNOWN_COLOUR = (0.5, 0.5, 0.5, 0.0)


def _ramp(x):
    """The confidence ramp: RGBA for x in [0, 1], red (T_CONF) to green (`high`)."""
    x = np.asarray(x, dtype=np.float64)
    return np.stack([1.0 - x, x, np.full_like(x, 0.1), np.ones_like(x)], axis=-1)


def _fraction(confidence, t_conf, high):
    high = high if high else 4.0 * t_conf
    return np.clip((np.asarray(confidence, dtype=np.float64) - t_conf)
                   / max(high - t_conf, 1e-9), 0.0, 1.0)


def confidence_colours(confidence, known, t_conf, high=None):
    """RGBA per point for one frame: red (at T_CONF) to green (at `high`, default 4 x T_CONF);
    unknown points grey and transparent."""
    rgba = _ramp(_fraction(confidence, t_conf, high))
    rgba[~np.asarray(known)] = UNKNOWN_COLOUR
    return rgba.astype(np.float32)


def confidence_bins(confidence, known, t_conf, bins, high=None):
    """The nearest of `bins` steps of the ramp per point (0 = red, bins - 1 = green), `bins`
    where unknown: a display that can only pick one of a few colours (bin_colours) per point."""
    index = np.rint(_fraction(confidence, t_conf, high) * (bins - 1)).astype(np.int32)
    index[~np.asarray(known)] = bins
    return index


def bin_colours(bins):
    """RGBA of each of confidence_bins' `bins` steps, then the unknown grey (opaque)."""
    rgba = np.concatenate([_ramp(np.linspace(0.0, 1.0, bins)), [UNKNOWN_COLOUR]])
    rgba[:, 3] = 1.0
    return rgba.astype(np.float32)


def summary(tracks):
    """Counts for the panel: trajectories, selected, known positions, mean confidence [1/m]."""
    confidence = tracks["confidence"]
    known = confidence > 0
    return {
        "trajectories": int(confidence.shape[1]),
        "selected": int(np.count_nonzero(tracks["selected"])),
        "frames": int(confidence.shape[0]),
        "mean_confidence": float(confidence[known].mean()) if known.any() else 0.0,
        "coverage": float(known.mean()) if known.size else 0.0,
    }
