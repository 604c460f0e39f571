"""Hand corrections of the deformation constraints, planned without bpy.

A *handle* is one constraint point: a selected trajectory (its tracked positions and
confidences) or a point the artist added on a scan vertex. The artist edits a handle's animated
position; wherever it differs from the tracked one, that frame's constraint becomes the artist's
position with the edit weight ("fully confident") and the target vertex is pinned onto it.
Muted frames drop the handle from that frame's constraint set, so the frame is solved exactly as
if the track had never been selected. Frames in a bad range take their constraints from the
frames around the range instead of the tracker.

plan_frame() turns this into what one native solve needs: the active handles, their positions,
confidences (scaled into weights by the deformer as in a bake), explicit weight overrides and the
pinned flags; solve_weights() makes the solve's weights of it with the bake's own (native) rules.
Rows are indices into the tracked frames (tracks["frames"]).
"""

import math
from dataclasses import dataclass, field

import numpy as np

# [m] an animated handle further than this from its tracked position is an edit (keyframes are
# float32: 1e-5 m is far above their rounding and far below any deliberate move).
EDIT_TOLERANCE = 1e-5


@dataclass
class Handle:
    """One constraint point over the F tracked frames."""

    target_vertex: int
    reference: np.ndarray           # (3,) position at the reference frame [m]
    animated: np.ndarray            # (F, 3) the handle's animated position at each row
    tracked: np.ndarray = None      # (F, 3) held tracked positions; None for an added handle
    confidence: np.ndarray = None   # (F,) confidence the bake uses (missing rows reduced)
    hold: np.ndarray = None         # (F,) its confidence where its component has no weight
    keyed: np.ndarray = None        # (F,) bool, rows an added handle is active at
    muted: np.ndarray = None        # (F,) bool
    name: str = ""

    @property
    def added(self):
        return self.tracked is None

    def edited(self):
        """(F,) bool: rows where the artist moved a tracked handle off its track."""
        if self.added:
            return np.zeros(len(self.animated), dtype=bool)
        return np.linalg.norm(self.animated - self.tracked, axis=1) > EDIT_TOLERANCE

    def active(self):
        rows = np.ones(len(self.animated), dtype=bool) if not self.added else self.keyed.copy()
        if self.muted is not None:
            rows &= ~self.muted
        return rows


@dataclass
class FramePlan:
    """The constraints of one frame row for LaplacianDeformer.solve_weighted."""

    handles: list                   # indices into the handle list, in order: the constraint set
    positions: np.ndarray           # (H, 3)
    confidence: np.ndarray          # (H,) scaled into weights like a bake
    weights: np.ndarray             # (H,) NaN = the bake's weight, inf = the edit weight,
                                    #   -s = blended: (1 - s) bake + s edit weight
    pinned: np.ndarray              # (H,) bool
    blended: list = field(default_factory=list)  # handles moved by a neighbouring edit
    hold: np.ndarray = None         # (H,) confidences where a component has no weight (0: none)


def held_tracks(positions, confidence, chosen, missing_weight, references=None, t_dist=None,
                carry_radius=0.0):
    """The bake's constraint inputs for the selected tracks `chosen`, from the same native code
    as meshcap._core's DeformToTracks (pipeline.h, HoldTracks): unknown positions hold the last
    known one and take missing_weight times its confidence; before a track's first known row (a
    late track) its confidence is 0 and its position the first known one. With references
    (H x 3 reference positions) and t_dist (constraints chosen over time), a held constraint
    with a known one within t_dist of it lets go (confidence 0). With carry_radius (metres, the
    bake's), a held position moves with the constraints near it. `hold` is the confidence a
    point takes when its mesh component has no weighted point (all late, or all let go, as on a
    scan of loose parts), so the component stays put as in the bake (solve_weights).
    positions [F, N, 3], confidence [F, N] -> (F, H, 3) float64 positions, (F, H) confidences
    and (F, H) hold confidences."""
    from .. import _core

    if references is not None:
        references = np.asarray(references, dtype=np.float64).reshape(-1, 3)
    return _core.held_tracks(positions, confidence, [int(n) for n in chosen], missing_weight,
                             references, t_dist or 0.0, carry_radius)


def smooth_falloff(distance, window):
    """1 at an edit, 0 at `window` + 1 frames from it, raised cosine in between."""
    if window <= 0 or distance > window:
        return 0.0
    return 0.5 * (1.0 + math.cos(math.pi * distance / (window + 1)))


def bad_rows(frame_count, ranges, frames):
    """(F,) bool from [(first, end), ...] capture-frame ranges (end excluded)."""
    bad = np.zeros(frame_count, dtype=bool)
    if not ranges:
        return bad
    frames = np.asarray(frames)
    for first, end in ranges:
        bad |= (frames >= first) & (frames < end)
    return bad


def _gap_rows(bad):
    """[(first_row, end_row), ...] of the runs of True in `bad`."""
    runs, row = [], 0
    while row < len(bad):
        if bad[row]:
            end = row
            while end < len(bad) and bad[end]:
                end += 1
            runs.append((row, end))
            row = end
        else:
            row += 1
    return runs


def interpolate_gaps(values, bad):
    """values (F, ...) with the rows in runs of `bad` rebuilt linearly from the good rows just
    before and after each run (held from the one side when the run touches an end)."""
    out = np.array(values, dtype=np.float64, copy=True)
    F = len(out)
    for first, end in _gap_rows(bad):
        before, after = first - 1, end
        if before < 0 and after >= F:
            raise ValueError("every frame is marked bad: nothing to interpolate from")
        for row in range(first, end):
            if before < 0:
                out[row] = out[after]
            elif after >= F:
                out[row] = out[before]
            else:
                s = (row - before) / (after - before)
                out[row] = (1.0 - s) * out[before] + s * out[after]
    return out


def edited_rows(handles, window=0, bad=None):
    """(F,) bool: rows whose constraints differ from the bake's (edits, mutes, added handles,
    bad rows) and, with a blend window, the rows an edit reaches."""
    F = len(handles[0].animated) if handles else (0 if bad is None else len(bad))
    bad = np.zeros(F, dtype=bool) if bad is None else np.asarray(bad, dtype=bool)
    rows = bad.copy()
    for handle in handles:
        edits = handle.edited()
        if handle.added:
            edits = handle.keyed.copy()
        edits &= ~bad
        if handle.muted is not None:
            rows |= handle.muted
        rows |= edits
        if window > 0 and edits.any():
            for row in np.flatnonzero(edits):
                rows[max(0, row - window):row + window + 1] = True
    return rows


def plan_frame(handles, row, window=0, bad=None):
    """The constraints of frame `row`: see FramePlan. Handles keep their list order (tracked ones
    in the bake's order first makes an unedited frame solve exactly as the bake did). A muted
    handle is left out as if never selected, also when that leaves a mesh component with no
    handle: the deformer then bridges that part to its nearest constrained one, which it follows
    (as a bake without those tracks would), rather than holding it on the muted tracks."""
    bad = np.zeros(len(handles[0].animated), dtype=bool) if bad is None else bad
    chosen, positions, confidence, weights, pinned, blended = [], [], [], [], [], []
    hold = []
    for index, handle in enumerate(handles):
        if not handle.active()[row]:
            continue
        chosen.append(index)
        hold.append(0.0 if handle.hold is None else float(handle.hold[row]))
        if handle.added:
            positions.append(handle.animated[row])
            confidence.append(0.0)
            weights.append(math.inf)
            pinned.append(True)
            continue
        edits = handle.edited()
        if bad[row]:
            # The artist's keys inside a bad range are the interpolated (or re-edited) positions;
            # the weight comes from the good frames around the range.
            positions.append(handle.animated[row])
            confidence.append(float(interpolate_gaps(handle.confidence, bad)[row]))
            weights.append(math.nan)
            pinned.append(False)
            continue
        if edits[row]:
            positions.append(handle.animated[row])
            confidence.append(float(handle.confidence[row]))
            weights.append(math.inf)
            pinned.append(True)
            continue
        p = handle.tracked[row]
        strength = 0.0
        if window > 0 and edits.any():
            rows = np.flatnonzero(edits & ~bad)
            before, after = rows[rows < row], rows[rows > row]
            parts = []
            for near in (before[-1:], after[:1]):
                if len(near):
                    s = smooth_falloff(abs(int(near[0]) - row), window)
                    if s > 0:
                        parts.append((s, handle.animated[near[0]] - handle.tracked[near[0]]))
            if parts:
                total = sum(s for s, _ in parts)
                strength = max(s for s, _ in parts)
                shift = sum(s * d for s, d in parts) / total
                p = p + strength * shift
                blended.append(index)
        positions.append(p)
        confidence.append(float(handle.confidence[row]))
        # NaN = the bake's weight; a blended row is pulled toward the edit weight.
        weights.append(math.nan if strength == 0 else -strength)
        pinned.append(False)
    return FramePlan(chosen, np.asarray(positions, dtype=np.float64).reshape(-1, 3),
                     np.asarray(confidence, dtype=np.float64), np.asarray(weights),
                     np.asarray(pinned, dtype=bool), blended, np.asarray(hold, dtype=np.float64))


def edit_weight(bake_weights, setting=0.0):
    """The weight of an artist's constraint: `setting` when > 0, else "fully confident": the
    largest weight the bake gives a tracked point of this frame."""
    if setting > 0:
        return float(setting)
    w = np.asarray(bake_weights, dtype=np.float64)
    w = w[np.isfinite(w) & (w > 0)]
    if not len(w):
        raise ValueError("no tracked constraint in this frame to take the edit weight from: "
                         "set Edit Weight")
    return float(w.max())


def final_weights(plan, bake_weights, edit):
    """Explicit weights from a plan, the weights the deformer gives its confidences and the
    edit weight (see FramePlan.weights)."""
    w = np.array(bake_weights, dtype=np.float64, copy=True)
    full = np.isinf(plan.weights)
    blend = np.isfinite(plan.weights) & (plan.weights < 0)
    w[full] = edit
    s = -plan.weights[blend]
    w[blend] = (1.0 - s) * w[blend] + s * edit
    return w


def solve_weights(deformer, plan, edit_setting=0.0):
    """The weights of frame `plan` for deformer.solve_weighted (deformer: the native
    LaplacianDeformer factored for the plan's handles). As in a bake, a mesh component on which
    no handle has weight (its tracks all late, or all let go) takes the handles' hold
    confidences (the native hold_unweighted, the bake's rule), so it stays put instead of
    leaving the solve undetermined; an edited, blended or added handle counts as weighted."""
    weighted = np.where(np.isnan(plan.weights), plan.confidence, 1.0)
    hold = plan.hold if plan.hold is not None else np.zeros(len(plan.handles))
    confidence = deformer.hold_unweighted(plan.confidence, hold, weighted)
    base = deformer.weights(plan.positions, confidence)
    return final_weights(plan, base, edit_weight(base, edit_setting))


def constraint_key(handles, plan):
    """What the factorisation depends on, besides the scan: the target vertices and reference
    positions of the active handles, in order."""
    return tuple((handles[i].target_vertex, tuple(float(x) for x in handles[i].reference))
                 for i in plan.handles)
