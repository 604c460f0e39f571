"""Hand-correcting frames: constraint handles, their edits and the re-solve of single frames.

Each constraint point is a handle object in the "MeshCap Handles" collection: a small sphere
(one shared mesh) whose location is keyframed along its trajectory at every tracked frame. The
artist corrects a frame with Blender's own tools (select, G, I to key); wherever the animated
position differs from the track, meshcap.core.edits makes it that frame's constraint. One object
per handle scales well past 50 handles (each is a handful of F-curves), keeps every edit an
ordinary keyframe that Blender's undo, dope sheet and graph editor know, and lets the object colour
show the confidence at the current frame (Solid shading, Color: Object).

Stored in the .blend, on each handle object: meshcap_vertex (target vertex), meshcap_reference
(reference position, world), meshcap_track (trajectory index, -1 for an added handle),
meshcap_order, meshcap_muted (flat [first, end) pairs of capture frames). On the tracks object:
meshcap_bad (the same for frames rebuilt from their neighbours).

The native deformer (factorisation of the scan's Laplacian for one constraint set) is kept for the
session in _DEFORMERS, keyed on the scan's geometry and the constraint set, so re-solving a frame
is one back-substitution."""

import dataclasses
import hashlib
import time
from collections import OrderedDict

import bpy
import numpy as np
from bpy.app.handlers import persistent
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

from ..core import bake, edits, text
from ..core import tracks as track_core
from . import mesh_cache, operators, paths, pipeline_ops, track_store

COLLECTION = "MeshCap Handles"
HANDLE_MESH = "MeshCap Handle"
LINKS = "MeshCap Handle Links"
HANDLE_RADIUS = 0.012  # [m]
MUTED_COLOUR = (0.35, 0.35, 0.35, 1.0)
EDITED_COLOUR = (0.1, 0.45, 1.0, 1.0)


def _native():
    from .. import _core

    return _core


# ---------------------------------------------------------------------------------------------
# Settings (their own property group, so the shared Scene.meshcap stays untouched)

class MeshCapEditSettings(bpy.types.PropertyGroup):
    edit_weight: FloatProperty(
        name="Edit Weight", default=0.0, min=0.0, soft_max=1000.0,
        description="Positional weight of an artist-edited constraint. 0 = fully confident: "
                    "the largest weight the bake gives a tracked point of that frame (Weight x "
                    "confidence / mean confidence)")
    blend_window: IntProperty(
        name="Blend Window", default=0, min=0, soft_max=25,
        description="Frames on either side of an edit that follow it with a smooth falloff, so "
                    "a fix does not pop (0 = the edited frame only)")
    frame_first: IntProperty(name="First", default=1, description="First frame (timeline)")
    frame_last: IntProperty(name="Last", default=1, description="Last frame (timeline)")
    last_solve_ms: FloatProperty(name="Last Re-solve", options={"SKIP_SAVE"})
    last_solve_frames: IntProperty(name="Frames Re-solved", options={"SKIP_SAVE"})


# ---------------------------------------------------------------------------------------------
# Handle objects

def handle_objects():
    collection = bpy.data.collections.get(COLLECTION)
    if collection is None:
        return []
    found = [o for o in collection.objects if "meshcap_vertex" in o]
    return sorted(found, key=lambda o: (int(o.get("meshcap_order", 0)), o.name))


def _handle_mesh():
    mesh = bpy.data.meshes.get(HANDLE_MESH)
    if mesh is None:
        import bmesh

        mesh = bpy.data.meshes.new(HANDLE_MESH)
        shape = bmesh.new()
        bmesh.ops.create_icosphere(shape, subdivisions=1, radius=HANDLE_RADIUS)
        shape.to_mesh(mesh)
        shape.free()
    return mesh


def _new_handle(scene, name, vertex, reference, order, track=-1):
    obj = bpy.data.objects.new(name, _handle_mesh())
    operators.ensure_collection(scene, COLLECTION).objects.link(obj)
    obj["meshcap_vertex"] = int(vertex)
    obj["meshcap_reference"] = [float(x) for x in reference]
    obj["meshcap_track"] = int(track)
    obj["meshcap_order"] = int(order)
    obj["meshcap_muted"] = []  # capture frames: Frame Offset does not move them
    obj[track_store.KEYED_OFFSET] = int(scene.meshcap.frame_offset)
    obj.hide_render = True
    obj.show_in_front = True
    return obj


def _key_trajectory(obj, blender_frames, positions):
    """Location keyframes at every tracked frame, linear (a straight line between samples)."""
    obj.animation_data_create()
    action = bpy.data.actions.new(f"{obj.name} Trajectory")
    obj.animation_data.action = action
    count = len(blender_frames)
    for axis in range(3):
        curve = action.fcurves.new("location", index=axis, action_group="MeshCap")
        curve.keyframe_points.add(count)
        co = np.empty((count, 2), dtype=np.float32)
        co[:, 0] = blender_frames
        co[:, 1] = positions[:, axis]
        curve.keyframe_points.foreach_set("co", co.ravel())
        curve.keyframe_points.foreach_set("interpolation", [1] * count)  # LINEAR
        curve.update()


def constraints_of_bake(tracks_obj):
    """(tracks, target_vertices) the last Bake used, in its order."""
    if "meshcap_constraints" not in tracks_obj or "meshcap_targets" not in tracks_obj:
        return None, None
    return list(tracks_obj["meshcap_constraints"]), list(tracks_obj["meshcap_targets"])


def remove_handles(objects=None):
    objects = handle_objects() if objects is None else objects
    for obj in objects:
        action = obj.animation_data.action if obj.animation_data else None
        bpy.data.objects.remove(obj)
        if action is not None and action.users == 0:
            bpy.data.actions.remove(action)


def follow_frame_offset(scene, previous):
    """After Frame Offset changed: each handle's keys move with it (as the tracks' do), so a
    Bake at the new offset finds its edits on the frames they were made on. `previous`: the
    offset before, for handles made before KEYED_OFFSET was recorded."""
    offset = int(scene.meshcap.frame_offset)
    for obj in handle_objects():
        delta = offset - int(obj.get(track_store.KEYED_OFFSET, previous))
        track_store.shift_keys(obj.animation_data.action if obj.animation_data else None, delta)
        obj[track_store.KEYED_OFFSET] = offset


def baked_carry_radius(tracks_obj):
    """How far the bake carried an unknown constraint with its neighbours (0 for a bake made
    before it did, which held it still)."""
    return float(tracks_obj.get("meshcap_carry_radius", 0.0))


def check_bake(scene, tracks_obj):
    """Hand correction edits a Shape Keys bake, at the Frame Offset it was baked with: refuses
    anything else with what to do (ValueError)."""
    scan = scene.meshcap.scan
    if scan is not None and mesh_cache.meshcap_modifier(scan) is not None:
        raise ValueError(f"'{scan.name}' is baked to a PC2 file: hand correction edits shape "
                         "keys (Bake To: Shape Keys, then Bake)")
    baked = tracks_obj.get("meshcap_frame_offset") if tracks_obj is not None else None
    if baked is not None and int(baked) != scene.meshcap.frame_offset:
        raise ValueError(f"Frame Offset is {scene.meshcap.frame_offset} but the bake used "
                         f"{int(baked)}: set it back, or Bake again (the handles' keys moved "
                         "with it)")


def create_handles(scene):
    """One handle per constraint of the last bake; replaces the existing handles."""
    tracks_obj = track_store.tracks_object()
    chosen, targets = constraints_of_bake(tracks_obj) if tracks_obj else (None, None)
    if not chosen:
        raise ValueError("no constraints yet: Bake first")
    check_bake(scene, tracks_obj)
    tracks = track_store.load(tracks_obj)
    settings = scene.meshcap
    held, _, _ = edits.held_tracks(tracks["positions"], tracks["confidence"], chosen, 0.0,
                                   carry_radius=baked_carry_radius(tracks_obj))
    # A late trajectory's reference position comes from the bake (it is unknown at row 0).
    references = np.asarray(tracks_obj.get("meshcap_references", []), dtype=np.float64)
    references = (references.reshape(-1, 3) if references.size == 3 * len(chosen)
                  else held[0])
    remove_handles()
    frames = tracks["frames"] + settings.frame_offset
    for order, (track, vertex) in enumerate(zip(chosen, targets)):
        obj = _new_handle(scene, f"MeshCap Handle {track:05d}", vertex, references[order], order,
                          track)
        _key_trajectory(obj, frames, held[:, order].astype(np.float32))
        # Its unedited positions (carried where the track ends), for the edited colour.
        obj["meshcap_tracked"] = held[:, order].astype(np.float32).ravel().tolist()
        obj.location = held[_current_row(scene, tracks["frames"]), order]
    tracks_obj["meshcap_bad"] = []
    _links_object(scene)
    update_display(scene)
    return handle_objects()


def refresh_references(tracks_obj):
    """Gives the handles of tracked constraints the reference positions of the last bake: a
    late trajectory's comes from the bake's association pass, which a re-bake with other
    settings may place elsewhere."""
    chosen, _ = constraints_of_bake(tracks_obj)
    references = np.asarray(tracks_obj.get("meshcap_references", []), dtype=np.float64)
    if references.size != 3 * len(chosen):
        return
    order = {track: i for i, track in enumerate(chosen)}
    for obj in handle_objects():
        track = int(obj["meshcap_track"])
        if track in order:
            obj["meshcap_reference"] = references[3 * order[track]:3 * order[track] + 3].tolist()


def add_handle(scene, vertex, location, blender_frame):
    """A new constraint on scan vertex `vertex`, keyed at `location` on one frame."""
    existing = handle_objects()
    if any(int(o["meshcap_vertex"]) == vertex for o in existing):
        raise ValueError(f"vertex {vertex} already has a handle")
    scan = scene.meshcap.scan
    V, _ = pipeline_ops.scan_arrays(scan)
    if not 0 <= vertex < len(V):
        raise ValueError(f"'{scan.name}' has no vertex {vertex} (it has {len(V)})")
    order = 1 + max([int(o.get("meshcap_order", 0)) for o in existing], default=-1)
    obj = _new_handle(scene, f"MeshCap Handle v{vertex}", vertex, V[vertex], order)
    obj.location = location
    obj.keyframe_insert("location", frame=blender_frame, group="MeshCap")
    _links_object(scene)
    update_display(scene)
    return obj


def _ranges(flat):
    flat = [int(x) for x in flat]
    return list(zip(flat[0::2], flat[1::2]))


def set_muted(obj, first, end, mute=True):
    """Mutes (or unmutes) capture frames first..end-1 of a handle."""
    covered = set()
    for a, b in _ranges(obj.get("meshcap_muted", [])):
        covered.update(range(a, b))
    span = set(range(first, end))
    covered = covered | span if mute else covered - span
    flat = []
    for frame in sorted(covered):
        if flat and flat[-1] == frame:
            flat[-1] = frame + 1
        else:
            flat += [frame, frame + 1]
    obj["meshcap_muted"] = flat


# ---------------------------------------------------------------------------------------------
# Reading the edits

def _location_curves(obj):
    """The x, y, z location F-curves of a handle, made where the artist cleared them."""
    if obj.animation_data is None:
        obj.animation_data_create()
    if obj.animation_data.action is None:
        obj.animation_data.action = bpy.data.actions.new(f"{obj.name}Action")
    action = obj.animation_data.action
    curves = {c.array_index: c for c in action.fcurves if c.data_path == "location"}
    for axis in range(3):
        if axis not in curves:
            curves[axis] = action.fcurves.new("location", index=axis)
            curves[axis].keyframe_points.insert(float(bpy.context.scene.frame_current),
                                                float(obj.location[axis]))
    return [curves[axis] for axis in range(3)]


def _curve_values(obj, blender_frames):
    """(F, 3) the handle's animated location at each frame (its keys where it has one)."""
    out = np.empty((len(blender_frames), 3))
    action = obj.animation_data.action if obj.animation_data else None
    curves = {c.array_index: c for c in action.fcurves if c.data_path == "location"} if action else {}
    keyed = np.zeros(len(blender_frames), dtype=bool)
    for axis in range(3):
        curve = curves.get(axis)
        if curve is None:
            out[:, axis] = obj.location[axis]
            continue
        co = np.empty(len(curve.keyframe_points) * 2, dtype=np.float32)
        curve.keyframe_points.foreach_get("co", co)
        key_frames, key_values = co[0::2], co[1::2]
        exact = np.zeros(len(blender_frames), dtype=bool)
        if len(key_frames):
            # Keys are sorted by frame; a frame with its own key takes that key's value.
            index = np.minimum(np.searchsorted(key_frames, blender_frames), len(key_frames) - 1)
            exact = key_frames[index] == blender_frames
            out[exact, axis] = key_values[index[exact]]
            keyed |= (blender_frames >= key_frames[0]) & (blender_frames <= key_frames[-1])
        if not exact.all():
            for row in np.flatnonzero(~exact):
                out[row, axis] = curve.evaluate(float(blender_frames[row]))
    return out, keyed


def read_state(scene):
    """(handles [edits.Handle], tracks dict, bad rows) from the .blend."""
    tracks_obj = track_store.tracks_object()
    tracks = track_store.load(tracks_obj)
    if tracks is None:
        raise ValueError("no tracks: run Track and Bake first")
    check_bake(scene, tracks_obj)
    settings = scene.meshcap
    frames = tracks["frames"]
    blender_frames = (frames + settings.frame_offset).astype(np.float64)
    objects = handle_objects()
    if not objects:
        raise ValueError("no handles: Create Handles first")
    chosen = [int(o["meshcap_track"]) for o in objects if int(o["meshcap_track"]) >= 0]
    count = tracks["confidence"].shape[1]
    stale = [o.name for o in objects if int(o["meshcap_track"]) >= count]
    if stale:
        now = text.count(count, "trajectory", "trajectories")
        raise ValueError(f"handle '{stale[0]}' belongs to an earlier Track ({now} now): "
                         "Create Handles again")
    missing_weight = _native().defaults()["missing_weight"]
    hand_over = float(tracks_obj.get("meshcap_hand_over", 0.0))
    references = [obj["meshcap_reference"] for obj in objects if int(obj["meshcap_track"]) >= 0]
    carry = baked_carry_radius(tracks_obj)
    held_p, held_c, hold = edits.held_tracks(
        tracks["positions"], tracks["confidence"], chosen, missing_weight,
        references if hand_over > 0 else None, hand_over if hand_over > 0 else None, carry)
    column = {track: i for i, track in enumerate(chosen)}
    bake_chosen, _ = constraints_of_bake(tracks_obj)
    if carry > 0 and bake_chosen and sorted(bake_chosen) != sorted(chosen):
        # A carried position depends on the neighbours carrying it: the handles' keys (their
        # tracked positions) were made from the whole bake's set, so a removed handle must not
        # move the others' (they would all read as edited).
        whole, _, _ = edits.held_tracks(tracks["positions"], tracks["confidence"], bake_chosen,
                                        missing_weight, carry_radius=carry)
        at = {track: i for i, track in enumerate(bake_chosen)}
        for track in chosen:
            if track in at:
                held_p[:, column[track]] = whole[:, at[track]]
    handles = []
    for obj in objects:
        animated, keyed = _curve_values(obj, blender_frames)
        muted = edits.bad_rows(len(frames), _ranges(obj.get("meshcap_muted", [])), frames)
        track = int(obj["meshcap_track"])
        handle = edits.Handle(int(obj["meshcap_vertex"]),
                              np.asarray(obj["meshcap_reference"], dtype=np.float64), animated,
                              muted=muted, name=obj.name)
        if track >= 0:
            handle.tracked = held_p[:, column[track]]
            handle.confidence = held_c[:, column[track]]
            handle.hold = hold[:, column[track]]
        else:
            handle.keyed = keyed
        handles.append(handle)
    bad = edits.bad_rows(len(frames), _ranges(tracks_obj.get("meshcap_bad", [])), frames)
    return handles, tracks, bad


# ---------------------------------------------------------------------------------------------
# Re-solving

_DEFORMERS = OrderedDict()
_MAX_DEFORMERS = 8


def _scan_key(V, F, deform):
    digest = hashlib.sha1(V.tobytes())
    digest.update(np.ascontiguousarray(F).tobytes())
    return digest.hexdigest(), tuple(sorted(deform.items()))


def deformer_for(V, F, handles, plan, deform, scan_key=None):
    """The native deformer factored for this scan, its options (settings.deform_options()) and
    this frame's constraint set (cached)."""
    key = (scan_key or _scan_key(V, F, deform), edits.constraint_key(handles, plan))
    deformer = _DEFORMERS.get(key)
    if deformer is not None:
        _DEFORMERS.move_to_end(key)
        return deformer
    native = _native()
    options = native.DeformOptions()
    for name, value in deform.items():
        setattr(options, name, value)
    deformer = native.LaplacianDeformer(options)
    targets = [handles[i].target_vertex for i in plan.handles]
    reference = np.array([handles[i].reference for i in plan.handles], dtype=np.float64)
    deformer.precompute(V, F, targets, reference)
    _DEFORMERS[key] = deformer
    while len(_DEFORMERS) > _MAX_DEFORMERS:
        _DEFORMERS.popitem(last=False)
    return deformer


def clear_cache():
    _DEFORMERS.clear()
    _FRAME_FITS.clear()
    _SCAN_PARTS.clear()


_FRAME_FITS = OrderedDict()  # (capture folder, options) -> native FrameFits (silhouettes)
_SCAN_PARTS = {}  # scan key -> how many parts the scan is made of


def baked_contour_options():
    """The contour fit's settings of the last bake that have no property, stored with the bake
    since they changed: the track weight (0.5 since session 7; older bakes used 2 if they store
    their rigid rounds, else 10), the proxy size (since session 8; older bakes fitted the whole
    scan, 0) and the rounds per frame (since session 10; older bakes did 2); and the silhouettes'
    Recover Soles (since session 12; older bakes are re-solved with the panel's)."""
    stored = track_store.tracks_object()
    if stored is None:
        return {}
    weight = 2.0 if "meshcap_rigid_iterations" in stored else 10.0
    options = {"contour_track_weight": float(stored.get("meshcap_contour_track_weight", weight)),
               "contour_proxy_vertices": int(stored.get("meshcap_contour_proxy_vertices", 0)),
               "contour_iterations": int(stored.get("meshcap_contour_iterations", 2))}
    if "meshcap_recover_depth" in stored:
        options["recover_depth"] = float(stored["meshcap_recover_depth"])
    return options


def baked_fits(settings, V, F, report=None, handles=None):
    """(fits, contour, parts): the native FrameFits of the bake's capture and options, and
    whether a re-solve re-applies the contour fit and the part fit, as the bake did.

    The contour fit: with Contour Fit ticked, unless the bake had no capture folder (it then
    skipped the fit too). A bake that fitted needs its capture (found again after a move, said
    through `report`): ValueError without it, rather than frames re-solved without the fit among
    fitted ones. The part fit (no setting): when the bake applied it (it had the capture; bakes
    older than `meshcap_part_fit_applied` do not say so and are re-solved without it) and the
    scan is of several parts, one of which holds none of `handles` (or one of them is muted
    somewhere: its part may then hold none); without the capture it is left out with a
    warning."""
    stored = track_store.tracks_object()
    contour = bool(settings.contour) and (stored is None or
                                          bool(stored.get("meshcap_contour_applied", True)))
    parts = stored is not None and bool(stored.get("meshcap_part_fit_applied", False))
    if parts and handles and not any(h.muted is not None and h.muted.any() for h in handles):
        parts = _native().scan_parts(V, F, held=[h.target_vertex for h in handles]) > 0
    elif parts:
        parts = _scan_parts(V, F) > 1
    if not (contour or parts):
        return None, False, False
    try:
        capture = paths.capture_folder(settings.id_data, report)
    except paths.CaptureMissing as error:
        if contour:
            raise ValueError(f"the bake fitted the contours to the capture's silhouettes, but "
                             f"{error} (or untick Contour Fit to re-solve without the fit)") \
                from error
        if report:
            report({"WARNING"}, f"MeshCap: {error}; re-solved without the part fit (the loose "
                   "parts the bake fitted to the silhouettes hang from their neighbours)")
        return None, False, False
    options = settings.pipeline_options()
    options.pop("frame_range", None)
    options.update(baked_contour_options())
    key = (capture, tuple(sorted(options.items())))
    fits = _FRAME_FITS.get(key)
    if fits is None:
        fits = _FRAME_FITS[key] = _native().FrameFits(capture, **options)
        while len(_FRAME_FITS) > 2:
            _FRAME_FITS.popitem(last=False)
    return fits, contour, parts


def _scan_parts(V, F):
    key = _scan_key(V, F, {})
    if key not in _SCAN_PARTS:
        _SCAN_PARTS.clear()  # one scan at a time
        _SCAN_PARTS[key] = _native().scan_parts(V, F)
    return _SCAN_PARTS[key]


def baked_deform_options(settings):
    """The deformer options of the last bake: the rigid rounds, volume scale and twist damping it
    stored (a bake from before they existed used none, the paper's solve), the current Weight."""
    options = settings.deform_options()
    stored = track_store.tracks_object()
    if stored is not None:
        options["rigid_iterations"] = int(stored.get("meshcap_rigid_iterations", 0))
        options["preserve_volume"] = bool(stored.get("meshcap_preserve_volume", False))
        options["twist_planarity"] = float(stored.get("meshcap_twist_planarity", 0.0))
    return options


def baked_restores_volume():
    """Whether the last bake gave each frame the scan's volume again after its contour fit (bakes
    since that was done say so; older ones kept the feature solve's volume only)."""
    stored = track_store.tracks_object()
    return stored is not None and bool(stored.get("meshcap_restore_volume_after_contour", False))


def solve_rows(scene, rows, state=None, report=None):
    """Deforms tracked frame rows with the edited constraints: {row: world #V x 3}. `report`
    (an operator's) hears that the capture folder was found again after a move."""
    settings, edit = scene.meshcap, scene.meshcap_edit
    scan = settings.scan
    if scan is None:
        raise ValueError("no baked scan: Bake first")
    handles, tracks, bad = state or read_state(scene)
    V, F = pipeline_ops.scan_arrays(scan)
    deform = baked_deform_options(settings)
    scan_key = _scan_key(V, F, deform)
    fits, contour, parts = baked_fits(settings, V, F, report, handles)
    restore_volume = contour and baked_restores_volume()
    out = {}
    for row in rows:
        frame = int(tracks["frames"][row])
        plan = edits.plan_frame(handles, row, edit.blend_window, bad)
        if not plan.handles:
            raise ValueError(f"frame {frame}: every handle is muted")
        try:
            deformer = deformer_for(V, F, handles, plan, deform, scan_key)
            weights = edits.solve_weights(deformer, plan, edit.edit_weight)
            out[row] = deformer.solve_weighted(plan.positions, weights, plan.pinned.tolist())
            # As the bake did. The handles stay where they were put, but for the restore's
            # re-scaling of the solve, which moves them slightly with the rest.
            held = [handles[i].target_vertex for i in plan.handles]
            if contour:
                # An edited handle's vertex stays on the handle; the others are held as the
                # bake held them.
                out[row] = fits.contour(V, F, held, out[row], frame,
                                        pinned=[bool(p) for p in plan.pinned])
                if restore_volume:
                    out[row] = deformer.restore_volume(out[row])
            if parts:
                # A part no handle holds is posed in the silhouettes, from its pose in the frame
                # before as baked, carried by its neighbour's motion since then. Not as just
                # re-solved: the fit is a discrete search, so a re-solve differs from the bake
                # by up to centimetres (robot), and carried on, frame after frame, by 0.45 m.
                previous = None
                if row > 0:
                    previous = _baked_world_frame(scan, int(tracks["frames"][row - 1]))
                out[row] = fits.parts(V, F, held, out[row], frame, previous=previous)
        except (ValueError, RuntimeError) as error:
            raise ValueError(f"frame {frame}: {error}") from error
    return out


def _baked_block(scan, frame):
    """The bake's shape key of capture frame `frame`; ValueError without it."""
    keys = scan.data.shape_keys.key_blocks if scan.data.shape_keys else None
    name = bake.key_name(int(frame))
    if keys is None or name not in keys:
        raise ValueError(f"'{scan.name}' has no shape key '{name}': Bake first")
    return keys[name]


def _baked_world_frame(scan, frame):
    _baked_block(scan, frame)
    return pipeline_ops.baked_world_frames(scan, [frame])[0]


def write_rows(scan, frames, solved):
    """Replaces the shape keys of the solved rows only (all of them or, if one is missing,
    none: ValueError)."""
    matrix = np.array(scan.matrix_world)
    blocks = {row: _baked_block(scan, frames[row]) for row in solved}
    for row, world in solved.items():
        blocks[row].data.foreach_set("co", bake.world_to_local(world, matrix).ravel())
    scan.data.update()


def resolve(scene, mode, report=None):
    """Re-solves the rows of `mode` (rows_for) with the handles' edits and replaces their shape
    keys; returns the rows. Re-solve's path, and a Bake's that kept the handles (Edited), so a
    re-bake keeps the edits as Bake then Re-solve Edited would."""
    pipeline_ops.object_mode(scene.meshcap.scan)
    state = read_state(scene)
    tracks = state[1]
    rows = rows_for(scene, mode, tracks, state)
    solved = solve_rows(scene, rows, state, report)
    write_rows(scene.meshcap.scan, tracks["frames"], solved)
    if rows:
        scene.meshcap.metrics_json = ""  # Evaluate measured the frames before
    return rows


def edited_rows_now(scene):
    """The rows the handles' edits change in the current bake; [] when there is nothing to
    edit (no handles, no Shape Keys bake)."""
    if not handle_objects():
        return []
    try:
        state = read_state(scene)
    except ValueError:
        return []
    return rows_for(scene, "EDITED", state[1], state)


def rows_for(scene, mode, tracks, state):
    frames = tracks["frames"]
    offset = scene.meshcap.frame_offset
    if mode == "CURRENT":
        current = scene.frame_current - offset
        rows = np.flatnonzero(frames == current)
        if not len(rows):
            raise ValueError(f"frame {scene.frame_current} (capture frame {current}) is not "
                             "a baked frame")
        return rows.tolist()
    if mode == "RANGE":
        edit = scene.meshcap_edit
        first, last = edit.frame_first - offset, edit.frame_last - offset
        rows = np.flatnonzero((frames >= first) & (frames <= last))
        if not len(rows):
            raise ValueError(f"no baked frame in {edit.frame_first}..{edit.frame_last}")
        return rows.tolist()
    if mode == "EDITED":
        handles, _, bad = state
        return np.flatnonzero(edits.edited_rows(handles, scene.meshcap_edit.blend_window,
                                                bad)).tolist()
    return list(range(len(frames)))


# ---------------------------------------------------------------------------------------------
# Display: colour by confidence at the current frame, a line to the target vertex

def _links_object(scene):
    """A curve of one 2-point poly spline per handle (handle -> target vertex), thick enough to
    see; Blender draws mesh edges 1 px wide in the theme's dark wire colour."""
    obj = bpy.data.objects.get(LINKS)
    if obj is None:
        curve = bpy.data.curves.new(LINKS, "CURVE")
        curve.dimensions = "3D"
        curve.bevel_depth = 0.002
        obj = bpy.data.objects.new(LINKS, curve)
        obj.hide_render = True
        obj.hide_select = True
        obj.show_in_front = True
        obj.color = (1.0, 0.6, 0.1, 1.0)
        operators.ensure_collection(scene, COLLECTION).objects.link(obj)
    return obj


def _current_row(scene, frames):
    capture = scene.frame_current - scene.meshcap.frame_offset
    return int(np.argmin(np.abs(np.asarray(frames) - capture))) if len(frames) else -1


def update_display(scene):
    objects = handle_objects()
    tracks_obj = track_store.tracks_object()
    if not objects or tracks_obj is None or "meshcap_frames" not in tracks_obj:
        return
    frames = list(tracks_obj["meshcap_frames"])
    row = _current_row(scene, frames)
    capture = frames[row]
    N = len(tracks_obj.data.vertices)
    confidence = tracks_obj["meshcap_confidence"][row * N:(row + 1) * N]
    offset = scene.meshcap.frame_offset
    tracks = np.array([int(o["meshcap_track"]) for o in objects])
    known = (tracks >= 0) & (tracks < N)  # a handle of an earlier Track has no trajectory here
    values = np.zeros(len(tracks))
    values[known] = np.asarray(confidence, dtype=np.float64)[tracks[known]]
    colours = track_core.confidence_colours(values, values > 0, scene.meshcap.t_conf)
    colours[:, 3] = 1.0
    idle = set()  # added handles outside their keys: no constraint at this frame
    for obj, track in zip(objects, tracks):
        if track < 0 and not _curve_values(obj, np.array([capture + offset]))[1][0]:
            idle.add(obj.name)
    for obj, track, colour in zip(objects, tracks, colours):
        muted = any(a <= capture < b for a, b in _ranges(obj.get("meshcap_muted", [])))
        if muted or obj.name in idle:
            colour = MUTED_COLOUR
        elif track < 0 or track >= N or _is_edited(obj, capture + offset, tracks_obj, row,
                                                    track):
            colour = EDITED_COLOUR
        colour = tuple(float(c) for c in colour)
        if tuple(obj.color) != colour:
            obj.color = colour
    _update_links(scene, objects, capture, idle)


def _is_edited(obj, blender_frame, tracks_obj, row, track):
    stored = obj.get("meshcap_tracked")
    if stored is not None and len(stored) >= 3 * (row + 1):
        tracked = np.array(stored[3 * row:3 * row + 3])
        return np.linalg.norm(np.array(obj.location) - tracked) > edits.EDIT_TOLERANCE
    # Handles made before they stored it: the track's own (held still) position.
    key = track_store.shape_keys.bake.key_name(int(tracks_obj["meshcap_frames"][row]))
    keys = tracks_obj.data.shape_keys
    if keys is None or key not in keys.key_blocks:
        return False
    tracked = np.array(keys.key_blocks[key].data[track].co)
    return np.linalg.norm(np.array(obj.location) - tracked) > edits.EDIT_TOLERANCE


def unkeyed_warning(scene):
    """What Re-solve, and a Bake that re-solves the edits, say of the handles moved but not
    keyed at the current frame (None when there are none)."""
    unkeyed = unkeyed_moves(scene)
    if not unkeyed:
        return None
    more = f" and {len(unkeyed) - 1} more" if len(unkeyed) > 1 else ""
    return (f"MeshCap: '{unkeyed[0]}'{more} moved but not keyed at frame {scene.frame_current}: "
            "the move was not used (key it with I > Location, then Re-solve)")


def unkeyed_moves(scene):
    """Names of the handles moved at the current frame but not keyed there: a re-solve reads
    their keys, so the move would be silently lost."""
    frame = float(scene.frame_current)
    moved = []
    for obj in handle_objects():
        keyed, _ = _curve_values(obj, np.array([frame]))
        if np.linalg.norm(np.array(obj.location) - keyed[0]) > edits.EDIT_TOLERANCE:
            moved.append(obj.name)
    return moved


def _baked_key(scan, capture):
    """The shape key the bake made for capture frame `capture` (the reference key off the baked
    frames), or None without keys: where the bake puts the scan's vertices, modifiers aside."""
    keys = scan.data.shape_keys
    if keys is None:
        return None
    return keys.key_blocks.get(bake.key_name(int(capture))) or keys.reference_key


def _update_links(scene, objects, capture, idle=()):
    """Each handle's line to its target vertex; none (a point) for the `idle` ones."""
    links = bpy.data.objects.get(LINKS)
    scan = scene.meshcap.scan
    block = _baked_key(scan, capture) if scan is not None else None
    if links is None or links.type != "CURVE" or block is None:
        return
    M = np.array(scan.matrix_world)
    splines = links.data.splines
    if len(splines) != len(objects):
        splines.clear()
        for _ in objects:
            splines.new("POLY").points.add(1)
    for spline, obj in zip(splines, objects):
        local = np.array(block.data[int(obj["meshcap_vertex"])].co, dtype=np.float64)
        vertex = M[:3, :3] @ local + M[:3, 3]
        spline.points[0].co = (*obj.location, 1.0)  # handles have no parent
        spline.points[1].co = (*obj.location, 1.0) if obj.name in idle else (*vertex, 1.0)


@persistent
def on_frame_change(scene, *args):
    update_display(scene)


@persistent
def on_depsgraph_update(scene, depsgraph):
    """Keys set (I), moved or deleted change whether a handle is edited at this frame: recolour
    then too, not only on the next frame change. Cheap otherwise: most updates (a move, a
    colour set here) touch no action, and only a handle's action counts."""
    actions = {u.id.name for u in depsgraph.updates if isinstance(u.id, bpy.types.Action)}
    if not actions:
        return
    if any(o.animation_data and o.animation_data.action
           and o.animation_data.action.name in actions for o in handle_objects()):
        update_display(scene)


# ---------------------------------------------------------------------------------------------
# Operators

def _selected_handles(context):
    return [o for o in context.selected_objects if "meshcap_vertex" in o]


class MESHCAP_OT_create_handles(bpy.types.Operator):
    """One handle per constraint of the last bake, animated along its trajectory and coloured
    by its confidence (replaces existing handles and their edits)"""

    bl_idname = "meshcap.create_handles"
    bl_label = "Create Handles"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return track_store.tracks_object() is not None

    def execute(self, context):
        try:
            objects = create_handles(context.scene)
        except ValueError as error:
            self.report({"ERROR"}, f"MeshCap: {error}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"MeshCap: {text.count(len(objects), 'handle')}")
        return {"FINISHED"}


class MESHCAP_OT_mute_handles(bpy.types.Operator):
    """Mute the selected handles over the frame range (they stop constraining those frames);
    with Unmute, give those frames back"""

    bl_idname = "meshcap.mute_handles"
    bl_label = "Mute Handles"
    bl_options = {"REGISTER", "UNDO"}

    mute: BoolProperty(name="Mute", default=True)
    use_range: BoolProperty(name="Range", default=True,
                            description="The panel's frame range, else the current frame")

    @classmethod
    def poll(cls, context):
        return bool(_selected_handles(context))

    def execute(self, context):
        scene = context.scene
        offset = scene.meshcap.frame_offset
        if self.use_range:
            first, last = scene.meshcap_edit.frame_first, scene.meshcap_edit.frame_last
        else:
            first = last = scene.frame_current
        if last < first:
            self.report({"ERROR"}, f"MeshCap: frame range {first}..{last} is empty")
            return {"CANCELLED"}
        handles = _selected_handles(context)
        for obj in handles:
            set_muted(obj, first - offset, last + 1 - offset, self.mute)
        update_display(scene)
        verb = "muted" if self.mute else "unmuted"
        self.report({"INFO"}, f"MeshCap: {verb} {text.count(len(handles), 'handle')} on "
                    f"{first}..{last}")
        return {"FINISHED"}


def _keyed_location(scene, scan, vertex):
    """World position of scan vertex `vertex` at the current frame as the bake's shape key puts
    it: the scan's modifiers (a Subdivision Surface added for rendering renumbers and moves the
    vertices) are not what the re-solve works on."""
    if not 0 <= vertex < len(scan.data.vertices):
        return None  # add_handle names it
    block = _baked_key(scan, scene.frame_current - scene.meshcap.frame_offset)
    return scan.matrix_world @ (block.data[vertex].co if block else scan.data.vertices[vertex].co)


class MESHCAP_OT_add_handle(bpy.types.Operator):
    """Add a constraint on a scan vertex (the active vertex in Edit Mode, or Vertex), keyed at
    the current frame where the vertex is now; move it and key it (I) to place it"""

    bl_idname = "meshcap.add_handle"
    bl_label = "Add Handle"
    bl_options = {"REGISTER", "UNDO"}

    vertex: IntProperty(name="Vertex", default=-1, min=-1,
                        description="Scan vertex index (-1 = the selected vertex)")

    @classmethod
    def poll(cls, context):
        return context.scene.meshcap.scan is not None and bool(handle_objects())

    def execute(self, context):
        scene = context.scene
        scan = scene.meshcap.scan
        vertex = self.vertex
        if vertex < 0:
            if scan.mode == "EDIT":
                bpy.ops.object.mode_set(mode="OBJECT")
            picked = [v.index for v in scan.data.vertices if v.select]
            if len(picked) != 1:
                self.report({"ERROR"}, f"MeshCap: select exactly one vertex of '{scan.name}' "
                            f"({len(picked)} selected)")
                return {"CANCELLED"}
            vertex = picked[0]
        try:
            obj = add_handle(scene, vertex, _keyed_location(scene, scan, vertex),
                             scene.frame_current)
        except ValueError as error:
            self.report({"ERROR"}, f"MeshCap: {error}")
            return {"CANCELLED"}
        for other in context.selected_objects:
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        self.report({"INFO"}, f"MeshCap: handle on vertex {vertex}")
        return {"FINISHED"}


class MESHCAP_OT_remove_handles(bpy.types.Operator):
    """Remove the selected handles: they no longer constrain any frame (Re-solve All to apply)"""

    bl_idname = "meshcap.remove_handles"
    bl_label = "Remove Handles"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return bool(_selected_handles(context))

    def execute(self, context):
        handles = _selected_handles(context)
        if len(handles) == len(handle_objects()):
            self.report({"ERROR"}, "MeshCap: at least one handle must stay")
            return {"CANCELLED"}
        remove_handles(handles)
        update_display(context.scene)
        self.report({"INFO"}, f"MeshCap: removed {text.count(len(handles), 'handle')}")
        return {"FINISHED"}


class MESHCAP_OT_interpolate_gaps(bpy.types.Operator):
    """Mark the frame range bad: its constraints are rebuilt from the frames around it (handles
    re-keyed along the interpolation) and the range is re-solved"""

    bl_idname = "meshcap.interpolate_gaps"
    bl_label = "Interpolate Gap"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return bool(handle_objects())

    def execute(self, context):
        scene = context.scene
        edit, offset = scene.meshcap_edit, scene.meshcap.frame_offset
        first, end = edit.frame_first - offset, edit.frame_last + 1 - offset
        if end <= first:
            self.report({"ERROR"}, "MeshCap: the frame range is empty")
            return {"CANCELLED"}
        try:
            pipeline_ops.object_mode(scene.meshcap.scan)
            tracks_obj = track_store.tracks_object()
            if tracks_obj is None:
                raise ValueError("no tracks: run Track and Bake first")
            ranges = _ranges(tracks_obj.get("meshcap_bad", [])) + [(first, end)]
            handles, tracks, _ = read_state(scene)
            bad = edits.bad_rows(len(tracks["frames"]), ranges, tracks["frames"])
            gap = edits.bad_rows(len(tracks["frames"]), [(first, end)], tracks["frames"])
            # Solve from the rebuilt positions first; the handles' keys, the gap and the shape
            # keys are written only once the solve went through (a failure changes nothing).
            rebuilt = {}
            for k, (obj, handle) in enumerate(zip(handle_objects(), handles)):
                if not handle.added:
                    rebuilt[obj.name] = edits.interpolate_gaps(handle.animated, bad)
                    animated = handle.animated.copy()
                    animated[gap] = rebuilt[obj.name][gap]
                    handles[k] = dataclasses.replace(handle, animated=animated)
            rows = np.flatnonzero(gap).tolist()
            solved = solve_rows(scene, rows, (handles, tracks, bad), self.report)
            write_rows(scene.meshcap.scan, tracks["frames"], solved)  # all rows or none
        except (ValueError, RuntimeError) as error:  # RuntimeError: the native FrameFits
            self.report({"ERROR"}, f"MeshCap: {error}")
            return {"CANCELLED"}
        blender_frames = tracks["frames"] + offset
        for obj in handle_objects():
            if obj.name not in rebuilt:
                continue
            curves = _location_curves(obj)
            for row in rows:
                for axis in range(3):
                    curves[axis].keyframe_points.insert(
                        float(blender_frames[row]), float(rebuilt[obj.name][row, axis]),
                        options={"REPLACE", "FAST"})
            for curve in curves:
                curve.update()
        tracks_obj["meshcap_bad"] = [x for pair in ranges for x in pair]
        scene.meshcap.metrics_json = ""  # Evaluate measured the frames before
        update_display(scene)
        self.report({"INFO"}, f"MeshCap: rebuilt {text.count(len(rows), 'frame')} from the "
                    "frames around")
        return {"FINISHED"}


class MESHCAP_OT_resolve(bpy.types.Operator):
    """Re-run only the deformation, with the edited constraints, and replace just those frames'
    shape keys (the factorisation is kept between calls)"""

    bl_idname = "meshcap.resolve"
    bl_label = "Re-solve"
    bl_options = {"REGISTER", "UNDO"}

    mode: EnumProperty(
        name="Frames", default="CURRENT",
        items=[("CURRENT", "Current", "The current frame"),
               ("RANGE", "Range", "The panel's frame range"),
               ("EDITED", "Edited", "Every frame with an edit, mute, added handle or gap, and "
                                    "the blend window around edits"),
               ("ALL", "All", "Every baked frame")])

    @classmethod
    def poll(cls, context):
        return context.scene.meshcap.scan is not None and bool(handle_objects())

    def execute(self, context):
        scene = context.scene
        start = time.perf_counter()
        unkeyed = unkeyed_warning(scene)
        try:
            rows = resolve(scene, self.mode, self.report)
        except (ValueError, RuntimeError) as error:  # RuntimeError: the native FrameFits
            self.report({"ERROR"}, f"MeshCap: {error}")
            return {"CANCELLED"}
        elapsed = 1000.0 * (time.perf_counter() - start)
        scene.meshcap_edit.last_solve_ms = elapsed
        scene.meshcap_edit.last_solve_frames = len(rows)
        update_display(scene)
        stored = track_store.tracks_object()
        if stored is not None and stored.get("meshcap_fit"):
            self.report({"WARNING"}, "MeshCap: the bake used the silhouette fit; re-solved "
                        "frames follow the constraints only (a Bake fits the frames without "
                        "edits again)")
        if unkeyed:
            self.report({"WARNING"}, unkeyed)
        self.report({"INFO"}, f"MeshCap: re-solved {text.count(len(rows), 'frame')} in "
                    f"{elapsed:.0f} ms")
        return {"FINISHED"}


class MESHCAP_PT_correct(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "MeshCap"
    bl_idname = "MESHCAP_PT_correct"
    bl_label = "Correct"
    bl_parent_id = "MESHCAP_PT_capture"

    def draw(self, context):
        scene = context.scene
        edit = scene.meshcap_edit
        layout = self.layout
        layout.operator("meshcap.create_handles", icon="EMPTY_SINGLE_ARROW")
        handles = handle_objects()
        if not handles:
            layout.label(text="Bake, then create handles", icon="INFO")
            return
        layout.label(text=f"{text.count(len(handles), 'handle')} (move, key: I)", icon="KEYFRAME")
        row = layout.row(align=True)
        row.operator("meshcap.add_handle", text="Add", icon="ADD")
        row.operator("meshcap.remove_handles", text="Remove", icon="REMOVE")
        row = layout.row(align=True)
        row.prop(edit, "frame_first")
        row.prop(edit, "frame_last")
        row = layout.row(align=True)
        row.operator("meshcap.mute_handles", text="Mute", icon="HIDE_ON").mute = True
        row.operator("meshcap.mute_handles", text="Unmute", icon="HIDE_OFF").mute = False
        layout.operator("meshcap.interpolate_gaps", icon="IPO_LINEAR")
        column = layout.column(align=True)
        column.prop(edit, "edit_weight")
        column.prop(edit, "blend_window")
        layout.label(text="Re-solve:")
        row = layout.row(align=True)
        for mode, label in (("CURRENT", "Frame"), ("RANGE", "Range"), ("EDITED", "Edited"),
                            ("ALL", "All")):
            row.operator("meshcap.resolve", text=label).mode = mode
        if edit.last_solve_frames:
            count = edit.last_solve_frames
            layout.label(text=f"{text.count(count, 'frame')} in "
                         f"{edit.last_solve_ms:.0f} ms", icon="CHECKMARK")


CLASSES = (MeshCapEditSettings, MESHCAP_OT_create_handles, MESHCAP_OT_mute_handles,
           MESHCAP_OT_add_handle, MESHCAP_OT_remove_handles, MESHCAP_OT_interpolate_gaps,
           MESHCAP_OT_resolve, MESHCAP_PT_correct)


def register():
    bpy.types.Scene.meshcap_edit = PointerProperty(type=MeshCapEditSettings)
    bpy.app.handlers.frame_change_post.append(on_frame_change)
    bpy.app.handlers.depsgraph_update_post.append(on_depsgraph_update)


def unregister():
    for handlers, handler in ((bpy.app.handlers.frame_change_post, on_frame_change),
                              (bpy.app.handlers.depsgraph_update_post, on_depsgraph_update)):
        if handler in handlers:
            handlers.remove(handler)
    del bpy.types.Scene.meshcap_edit
