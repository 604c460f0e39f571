"""Track, Align Scan, Bake and Evaluate: the pipeline's stages on Blender data.

Track runs the native tracker in a worker thread (meshcap.core.jobs); a modal operator with a
0.1 s timer copies its progress into the status bar and the panel, Esc cancels. Without a window
(blender -b) the same job runs to completion before the operator returns. Only the main thread
touches bpy data."""

import json
import os

import bpy
import numpy as np
from mathutils import Matrix

from ..core import jobs
from ..core.text import count, in_blender_terms
from ..core import tracks as track_core
from . import mesh_cache, paths, shape_keys, track_store


def _native():
    from .. import _core

    return _core


def object_mode(obj):
    """Leaves Edit Mode (or any other) on `obj`: its mesh and shape keys are only up to date in
    Object Mode, and keys written in Edit Mode are overwritten when it is left. mode_set acts on
    the view layer's active object, so `obj` is made active for it. ValueError if it stays."""
    if obj is None or obj.mode == "OBJECT":
        return
    view_layer = bpy.context.view_layer
    previous = view_layer.objects.active
    view_layer.objects.active = obj
    try:
        bpy.ops.object.mode_set(mode="OBJECT")
    except RuntimeError:
        pass
    finally:
        if previous is not None and previous.mode == "OBJECT":
            view_layer.objects.active = previous
    if obj.mode != "OBJECT":
        raise ValueError(f"'{obj.name}' is in {obj.mode.title()} Mode: leave it first")


# The exception behind the last error a pipeline operator reported (None: a refusal of its
# own): the batch's exit status tells bad input (ValueError) from a failed computation by it.
_LAST_ERROR = {"error": None}


def last_error():
    return _LAST_ERROR["error"]


def clear_last_error():
    _LAST_ERROR["error"] = None


def _report_error(operator, error, message=None):
    _LAST_ERROR["error"] = error
    operator.report({"ERROR"}, in_blender_terms(message or f"MeshCap: {error}"))


def _object_mode_or_report(obj, operator):
    try:
        object_mode(obj)
    except ValueError as error:
        operator.report({"ERROR"}, f"MeshCap: {error}")
        return False
    return True


# The Track job of this Blender session: the scene's `running` flag only mirrors it (a flag in
# the .blend survives a save made during a Track, an undo or a reload; the job does not).
_TRACK = {"job": None, "scene": None, "cache": None}


def track_running():
    job = _TRACK["job"]
    return job is not None and job.state == jobs.Job.RUNNING


def scan_object(context):
    settings = context.scene.meshcap
    obj = settings.scan
    if obj is None and context.active_object is not None and context.active_object.type == "MESH":
        obj = context.active_object
    return obj if obj is not None and obj.name != track_store.OBJECT_NAME else None


def scan_arrays(obj):
    """The scan's rest shape in world coordinates (V float64 #V x 3) and its triangles (F)."""
    mesh = obj.data
    vertices = len(mesh.vertices)
    co = np.empty(vertices * 3, dtype=np.float32)
    if mesh.shape_keys is not None:
        mesh.shape_keys.reference_key.data.foreach_get("co", co)
    else:
        mesh.vertices.foreach_get("co", co)
    mesh.calc_loop_triangles()
    F = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", F)
    M = world_matrix(obj)
    V = co.reshape(vertices, 3).astype(np.float64) @ M[:3, :3].T + M[:3, 3]
    return V, F.reshape(-1, 3)


def world_matrix(obj):
    """matrix_world in double precision: Blender stores it in float32, so Align Scan keeps its
    exact result beside it, used while the artist has not moved the scan since."""
    M = np.array(obj.matrix_world, dtype=np.float64)
    stored = obj.get("meshcap_matrix_world")
    if stored is not None and len(stored) == 16:
        exact = np.asarray(stored, dtype=np.float64).reshape(4, 4)
        if np.abs(exact - M).max() < 1e-6:
            return exact
    return M


def cache_dir(context):
    """The tracking cache of a Track started now (blender/paths.py: the setting, else next to the
    .blend; before the first save a temporary folder, moved next to it on save)."""
    return paths.cache_dir(context.scene, create=True)


def _capture(context, operator):
    """The capture folder, found again after the project moved; None after reporting."""
    return paths.capture_or_report(context.scene, operator)


def show_progress(context, settings, job):
    """A running job's progress into the panel and the status bar; returns the job's state."""
    state, stage, camera, frame, fraction = job.snapshot()
    settings.progress = 100.0 * fraction
    settings.status = jobs.describe(stage, camera, frame, fraction)
    context.workspace.status_text_set(settings.status + "  (Esc to cancel)")
    for area in context.screen.areas:
        if area.type == "VIEW_3D":
            area.tag_redraw()
    return state


class _BackgroundJob:
    """An operator whose work runs as a jobs.Job: to the end when called from a script, else in
    the background with progress in the panel and the status bar; Esc cancels. Subclasses give
    _start(context) -> started Job or None (after reporting) and _finish(context, job)."""

    _job = None
    _timer = None

    @classmethod
    def poll(cls, context):  # a capture to work on, and no Track running
        return bool(context.scene.meshcap.capture_dir) and not track_running()

    def _settings(self, context):  # where the progress shows
        return context.scene.meshcap

    def execute(self, context):  # no event loop (scripts, blender -b): run to the end
        job = self._start(context)
        if job is None:
            return {"CANCELLED"}
        job.join()
        return self._finish(context, job)

    def invoke(self, context, event):
        self._job = self._start(context)
        if self._job is None:
            return {"CANCELLED"}
        self._timer = context.window_manager.event_timer_add(0.1, window=context.window)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.cancel()
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if show_progress(context, self._settings(context), self._job) == jobs.Job.RUNNING:
            return {"PASS_THROUGH"}
        context.window_manager.event_timer_remove(self._timer)
        context.workspace.status_text_set(None)
        return self._finish(context, self._job)


def _camera_named(problem):
    """The camera a capture message names ("...: camera 'cam03': frame 17 ..."), or ""."""
    start = problem.find("camera '")
    if start < 0:
        return ""
    start += len("camera '")
    return problem[start:problem.find("'", start)]


def _is_frame_problem(problem):
    camera = _camera_named(problem)
    return bool(camera) and f"camera '{camera}': frame " in problem


class MESHCAP_OT_check_capture(_BackgroundJob, bpy.types.Operator):
    """Decode every frame, plate and mask of the capture as Track would and list each unusable
    one (file, camera, frame), before a long Track finds it; in the background, Esc cancels"""

    bl_idname = "meshcap.check_capture"
    bl_label = "Check Images"
    bl_options = {"REGISTER"}

    def _start(self, context):
        folder = _capture(context, self)
        if folder is None:
            return None
        trim, native = context.scene.meshcap.trim, _native()
        return jobs.Job(lambda progress: native.check_capture(folder, trim=trim,
                                                              progress=progress),
                        name="MeshCap Check").start()

    def _finish(self, context, job):
        settings = context.scene.meshcap
        settings.progress = 0.0
        if job.state == jobs.Job.CANCELLED:
            settings.status = "MeshCap: check cancelled"
            self.report({"WARNING"}, settings.status)
            return {"CANCELLED"}
        if job.state == jobs.Job.FAILED:
            settings.status = f"MeshCap: {in_blender_terms(job.error)}"
            self.report({"ERROR"}, settings.status)
            return {"CANCELLED"}
        problems = job.result
        seconds = job.finished - job.started
        if not problems:
            settings.status = f"MeshCap: every image decodes at its camera's size ({seconds:.1f} s)"
            self.report({"INFO"}, settings.status)
            return {"FINISHED"}
        # One line per camera: a camera's images are usually unusable for one cause (resized
        # frames), and 200 lines of it bury the other cameras. `meshcap info --check` lists all.
        by_camera = {}
        for problem in problems:
            by_camera.setdefault(_camera_named(problem), []).append(problem)
        for camera, found in by_camera.items():
            more = f" (and {len(found) - 1} more of camera '{camera}')" if len(found) > 1 else ""
            self.report({"WARNING"}, f"MeshCap: {in_blender_terms(found[0])}{more}")
        # The summary quotes a frame's problem when there is one: its advice (a resize) is
        # what a plate's or mask's lacks.
        first = next((p for p in problems if _is_frame_problem(p)), problems[0])
        settings.status = (f"MeshCap: {count(len(problems), 'unusable image')} in "
                           f"{count(len(by_camera), 'camera')}, e.g. {in_blender_terms(first)}")
        self.report({"ERROR"}, settings.status)
        return {"CANCELLED"}


class MESHCAP_OT_track(_BackgroundJob, bpy.types.Operator):
    """Hybrid SIFT + optical flow 3D point tracking of the capture (paper section 4), in the
    background; Esc cancels, and a cancelled run resumes from its cache"""

    bl_idname = "meshcap.track"
    bl_label = "Track"
    bl_options = {"REGISTER", "UNDO"}  # Blender pushes the state after the results

    def _start(self, context):
        folder = _capture(context, self)
        if folder is None:
            return None
        settings = context.scene.meshcap
        options = dict(settings.track_options(), cache_dir=cache_dir(context))
        native = _native()
        job = jobs.Job(lambda progress: native.track(folder, progress=progress, **options),
                       name="MeshCap Track")
        settings.running, settings.progress, settings.status = True, 0.0, "MeshCap: starting"
        _TRACK["job"], _TRACK["scene"] = job, context.scene.name
        _TRACK["cache"] = options["cache_dir"]
        return job.start()

    def _settings(self, context):  # the scene that started it, even after a scene switch
        return bpy.data.scenes.get(_TRACK["scene"] or "", context.scene).meshcap

    def _finish(self, context, job):
        # Into the scene that started it, even if the user switched scenes meanwhile.
        scene = bpy.data.scenes.get(_TRACK["scene"] or "", context.scene)
        settings = scene.meshcap
        settings.running = False
        # A first save made during the Track left its temporary cache where it was: move it now.
        # Why it stays, if it cannot move, ends the message that replaces the status.
        staying = paths.adopt_pending_caches().get(scene.name)

        def with_note(message):
            return f"{message}; {staying[len('MeshCap: '):]}" if staying else message

        if job.state == jobs.Job.CANCELLED:
            settings.status = with_note("MeshCap: tracking cancelled (Track again resumes)")
            self.report({"WARNING"}, settings.status)
            return {"CANCELLED"}
        if job.state == jobs.Job.FAILED:
            settings.status = with_note(f"MeshCap: {in_blender_terms(job.error)}")
            _report_error(self, job.error, settings.status)
            return {"CANCELLED"}
        result = job.result
        # The results replace the tracks and remove the handles: one Ctrl+Z must give back the
        # state just before (edits made while it ran too), not the last step before it started.
        settings.status, settings.progress = "", 0.0  # not a progress line in that state
        _push_undo(context, "Before Track")
        from . import handles  # the handles import this module

        if handles.handle_objects():
            # They point into the old trajectories: their edits cannot carry over.
            handles.remove_handles()
            self.report({"WARNING"}, "MeshCap: the handles of the previous Track were removed "
                        "(Bake and Create Handles again)")
        track_store.store(scene, result)
        summary = track_core.summary(result)
        settings.trajectories = summary["trajectories"]
        settings.selected = 0
        settings.mean_confidence = summary["mean_confidence"]
        for warning in result["stats"]["warnings"]:
            self.report({"WARNING"}, f"MeshCap: {warning}")
        seconds = job.finished - job.started
        self.report({"INFO"}, with_note(
            f"MeshCap: {count(summary['trajectories'], 'trajectory', 'trajectories')}, mean "
            "confidence "
            f"{summary['mean_confidence']:.0f} 1/m ({seconds:.1f} s)"))
        # The panel's next line gives the trajectories and their confidence.
        settings.status = with_note(f"MeshCap: tracked in {seconds:.1f} s")
        return {"FINISHED"}


def _push_undo(context, message):
    """An undo step of the state now, if one can hold it; the caller goes on either way."""
    # Outside Object Mode (a Track ending while the user is in Edit Mode) the push would be an
    # edit-mesh step, which holds no tracks and would only add a stray Ctrl+Z: skip it.
    if context.mode != "OBJECT":
        return False
    try:
        bpy.ops.ed.undo_push(message=message)
    except RuntimeError:  # its poll failed (no undo stack): losing the results would be worse
        return False
    return True


class MESHCAP_OT_align_scan(bpy.types.Operator):
    """Move the scan onto the subject at the first processed frame (PCA of the visual hull,
    silhouette overlap, ICP). Move it by hand afterwards if needed: Bake uses where it is"""

    bl_idname = "meshcap.align_scan"
    bl_label = "Align Scan"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return bool(context.scene.meshcap.capture_dir) and scan_object(context) is not None

    def execute(self, context):
        folder = _capture(context, self)
        obj = scan_object(context)
        if folder is None:
            return {"CANCELLED"}
        if obj is None or len(obj.data.polygons) == 0:
            self.report({"ERROR"}, "MeshCap: the scan must be a mesh object with faces")
            return {"CANCELLED"}
        if not _object_mode_or_report(obj, self):
            return {"CANCELLED"}
        settings = context.scene.meshcap
        V, F = scan_arrays(obj)
        frame = settings.frame_begin if settings.use_frame_range else 0
        try:
            result = _native().align_scan(folder, V, F, frame=frame, scan_name=f"'{obj.name}'",
                                          **settings.pipeline_options())
        except (ValueError, RuntimeError) as error:
            _report_error(self, error)
            return {"CANCELLED"}
        motion = np.eye(4)
        motion[:3, :3], motion[:3, 3] = result["R"], result["t"]
        exact = motion @ world_matrix(obj)
        obj.matrix_world = Matrix(exact.tolist())
        obj["meshcap_matrix_world"] = exact.ravel().tolist()
        native = _native()
        overlap, low = result["overlap"], native.LOW_ALIGNMENT_OVERLAP
        if settings.align == "none":  # only measured: the advice is to align
            done = "MeshCap: left where it is (Align None)"
            if overlap < low:
                self.report({"WARNING"}, (
                    f"{done}: its silhouette overlap at capture frame {frame} is {overlap:.3f}, "
                    f"below {low:g} (a good alignment scores about 0.9): it is not on the "
                    "subject, or not the subject's size (world units are metres); Align Auto "
                    "places it"))
            else:
                self.report({"INFO"}, f"{done}, silhouette overlap {overlap:.3f}")
        elif overlap < low:  # the advice `meshcap run` gives, in the panel's names
            self.report({"WARNING"}, (
                f"MeshCap: aligned, but the silhouette overlap at capture frame {frame} is "
                f"{overlap:.3f}, below {low:g} "
                + native.low_alignment_advice("Align None", "Frame Range")))
        else:
            self.report({"INFO"}, f"MeshCap: aligned, silhouette overlap {overlap:.3f}")
        return {"FINISHED"}


class MESHCAP_OT_bake(bpy.types.Operator):
    """Deform the scan through every tracked frame (Laplacian deformation, paper section 5)
    and store one shape key per frame (or a PC2 file and a Mesh Cache modifier); re-baking
    replaces only MeshCap's keys or modifier"""

    bl_idname = "meshcap.bake"
    bl_label = "Bake"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return scan_object(context) is not None

    def execute(self, context):
        obj = scan_object(context)
        tracks = track_store.load()
        if tracks is None:
            self.report({"ERROR"}, "MeshCap: nothing to bake yet: run Track first")
            return {"CANCELLED"}
        if len(obj.data.polygons) == 0:
            self.report({"ERROR"}, f"MeshCap: '{obj.name}' has no faces to deform")
            return {"CANCELLED"}
        if not _object_mode_or_report(obj, self):
            return {"CANCELLED"}
        settings = context.scene.meshcap
        V, F = scan_arrays(obj)
        # The silhouette fit and the late tracks' first pass read the capture's silhouettes.
        try:
            capture = paths.capture_folder(context.scene, self.report)
        except paths.CaptureMissing as error:
            if settings.fit:
                self.report({"ERROR"}, f"MeshCap: the silhouette fit needs the capture: {error}")
                return {"CANCELLED"}
            # The part fit (on, no setting) reads them too: always said.
            self.report({"WARNING"}, f"MeshCap: {error}; baked without the contour fit, the "
                        "part fit and the late tracks' silhouettes")
            capture = None  # the late tracks' first pass then goes without the hull or contour fit
        try:
            result = _native().deform_tracks(V, F, tracks["positions"], tracks["confidence"],
                                             tracks["frames"], capture=capture,
                                             **settings.pipeline_options())
        except (ValueError, RuntimeError) as error:
            _report_error(self, error)
            return {"CANCELLED"}
        from . import handles  # the handles import this module

        # A PC2 file holds no edits: read which frames had them before the keys go.
        lost_edits = handles.edited_rows_now(context.scene) if settings.bake_mode == "MESH_CACHE" \
            else []
        where = "as shape keys"
        try:
            if settings.bake_mode == "MESH_CACHE":
                path = mesh_cache.bake_frames(obj, tracks["frames"], result["vertices"],
                                              settings.frame_offset, settings.pc2_path)
                where = f"into {path}"
                earlier = mesh_cache.earlier_files(path)
                if earlier:  # never overwritten: say what they hold on disk
                    mib = sum(os.path.getsize(f) for f in earlier) / 2**20
                    where += (f" ({count(len(earlier), 'earlier PC2 file')} beside it, "
                              f"{mib:.1f} MiB, kept for undo and other .blends; delete them "
                              "when done)")
                shape_keys.remove_meshcap_keys(obj)
            else:
                shape_keys.bake_frames(obj, tracks["frames"], result["vertices"],
                                       settings.frame_offset)
                mesh_cache.remove(obj)
        except (ValueError, OSError) as error:
            _report_error(self, error, f"MeshCap: cannot bake '{obj.name}': {error}")
            return {"CANCELLED"}
        stored = track_store.tracks_object()
        stored["meshcap_selected"] = [int(s) for s in result["selected"]]
        stored["meshcap_fit"] = bool(settings.fit)
        # Whether the contour fit ran (a missing capture folder skips it), and the Frame
        # Offset the keys were written with: a re-solve must do and read the same.
        stored["meshcap_contour_applied"] = bool(settings.contour and capture is not None)
        # The part fit (no setting) ran with the capture; a re-solve poses the loose parts too.
        stored["meshcap_part_fit_applied"] = capture is not None
        stored["meshcap_frame_offset"] = int(settings.frame_offset)
        # Constraints chosen over time hand over within T_DIST; the re-solve must do the same.
        stored["meshcap_hand_over"] = float(settings.t_dist) if settings.select_over_time else 0.0
        # The deformer the bake used (rigid rounds, volume scale): a re-solve must use the same,
        # even after the settings change.
        stored["meshcap_rigid_iterations"] = int(settings.rigid_iterations)
        stored["meshcap_preserve_volume"] = bool(settings.preserve_volume)
        stored["meshcap_restore_volume_after_contour"] = True
        # The silhouettes the contour fit followed (Recover Soles): the re-solve fits the same.
        stored["meshcap_recover_depth"] = float(settings.recover_depth)
        # The contour fit's hold on the track vertices, proxy size and rounds, and the deformer's
        # twist damping (the native defaults; no properties).
        defaults = _native().defaults()
        stored["meshcap_contour_track_weight"] = float(defaults["contour_track_weight"])
        stored["meshcap_contour_proxy_vertices"] = int(defaults["contour_proxy_vertices"])
        stored["meshcap_contour_iterations"] = int(defaults["contour_iterations"])
        stored["meshcap_twist_planarity"] = float(defaults["twist_planarity"])
        stored["meshcap_carry_radius"] = float(defaults["carry_radius"])
        # The constraint set in the bake's order, for the handles (blender/handles.py).
        before = ([int(n) for n in stored.get("meshcap_constraints", [])],
                  [int(v) for v in stored.get("meshcap_targets", [])], settings.scan)
        stored["meshcap_constraints"] = [int(n) for n in result["tracks"]]
        stored["meshcap_targets"] = [int(v) for v in result["target_vertices"]]

        if handles.handle_objects() and before != (list(stored["meshcap_constraints"]),
                                                   list(stored["meshcap_targets"]), obj):
            # They are the previous constraints: a re-solve would put those back on this bake.
            handles.remove_handles()
            self.report({"WARNING"}, "MeshCap: the handles of the previous Bake were removed, "
                        "its constraints changed (Create Handles again)")
        stored["meshcap_references"] = [float(x) for x in
                                        np.asarray(result["reference_positions"]).ravel()]
        stored.data.attributes["selected"].data.foreach_set(
            "value", result["selected"].astype(np.float32))
        settings.scan = obj
        # The timeline plays the baked frames, wherever Frame Offset put them (as Import
        # Capture sets it to the whole capture).
        scene = context.scene
        scene.frame_start = settings.frame_offset + int(tracks["frames"][0])
        scene.frame_end = settings.frame_offset + int(tracks["frames"][-1])
        settings.selected = len(result["tracks"])
        settings.baked_frames = len(tracks["frames"])
        settings.metrics_json = ""  # Evaluate measured the previous bake
        kept = ""
        handles.refresh_references(stored)
        if lost_edits and handles.handle_objects():
            self.report({"WARNING"}, f"MeshCap: the handles' edits on "
                        f"{count(len(lost_edits), 'frame')} are not in the PC2 file: hand "
                        "correction works on a Shape Keys bake (Bake To: Shape Keys, then Bake)")
        if handles.handle_objects() and settings.bake_mode == "SHAPE_KEYS":
            # The kept handles' edits go on the new keys, by Re-solve Edited's own path, with
            # the deformer and fit just stored: else the edits would be on the handles only.
            unkeyed = handles.unkeyed_warning(scene)
            if unkeyed:
                self.report({"WARNING"}, unkeyed)
            try:
                rows = handles.resolve(scene, "EDITED", self.report)
            except (ValueError, RuntimeError) as error:  # the bake itself stands
                self.report({"WARNING"}, f"MeshCap: the handles' edits are not on the new "
                            f"bake: {error} (Re-solve Edited once that is fixed)")
            else:
                handles.update_display(scene)
                if rows:
                    kept = f"; kept the edits on {count(len(rows), 'frame')}"
                if rows and settings.fit:
                    self.report({"WARNING"}, "MeshCap: the frames with edits follow the "
                                "constraints only, without the silhouette fit")
        self.report({"INFO"}, f"MeshCap: baked {count(len(tracks['frames']), 'frame')} on "
                    f"'{obj.name}' {where} with {count(len(result['tracks']), 'constraint')}"
                    f"{kept}")
        return {"FINISHED"}


def baked_world_frames(obj, frames):
    """The baked shape keys (or Mesh Cache samples) of `frames` in world coordinates."""
    M = np.array(obj.matrix_world)
    cached = mesh_cache.baked_local_frames(obj)
    if cached is not None:
        if len(cached) != len(frames):
            raise ValueError(f"'{obj.name}': the Mesh Cache file has {len(cached)} frames, the "
                             f"tracks {len(frames)} (bake again)")
        return np.stack([shape_keys.bake.local_to_world(c, M) for c in cached]).astype(
            np.float32)
    keys = obj.data.shape_keys.key_blocks
    vertices = len(obj.data.vertices)
    out = np.empty((len(frames), vertices, 3), dtype=np.float32)
    buffer = np.empty(vertices * 3, dtype=np.float32)
    for row, frame in enumerate(frames):
        keys[shape_keys.bake.key_name(int(frame))].data.foreach_get("co", buffer)
        out[row] = shape_keys.bake.local_to_world(buffer.reshape(vertices, 3), M)
    return out


class MESHCAP_OT_evaluate(bpy.types.Operator):
    """Measure the baked animation: multi-view silhouette overlap, volume change and triangle
    quality per frame (as metrics.json)"""

    bl_idname = "meshcap.evaluate"
    bl_label = "Evaluate"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return context.scene.meshcap.baked_frames > 0 and scan_object(context) is not None

    def execute(self, context):
        folder = _capture(context, self)
        if folder is None:
            return {"CANCELLED"}
        obj = scan_object(context)
        tracks = track_store.load()
        baked = obj.data.shape_keys is not None or mesh_cache.meshcap_modifier(obj) is not None
        if tracks is None or not baked:
            self.report({"ERROR"}, "MeshCap: bake before evaluating")
            return {"CANCELLED"}
        if not _object_mode_or_report(obj, self):
            return {"CANCELLED"}
        V, F = scan_arrays(obj)
        frames = tracks["frames"]
        # Against the silhouettes the bake's contour fit followed (its Recover Soles), as
        # meshcap run measures; bakes from before session 12 stored none: the panel's.
        stored = track_store.tracks_object()
        depth = context.scene.meshcap.recover_depth
        if stored is not None and "meshcap_recover_depth" in stored:
            depth = stored["meshcap_recover_depth"]
        try:
            metrics = _native().measure_frames(folder, V, F, baked_world_frames(obj, frames),
                                               frames, recover_depth=float(depth))
        except (ValueError, RuntimeError, KeyError) as error:
            _report_error(self, error)
            return {"CANCELLED"}
        summary = {
            "overlap": float(np.mean([m["overlap"] for m in metrics])),
            "volume_change": float(np.mean([abs(m["volume_change"]) for m in metrics])),
            "triangle_quality": float(np.mean([m["triangle_quality"] for m in metrics])),
            "triangle_quality_change": float(np.mean([m["triangle_quality_change"]
                                                      for m in metrics])),
        }
        context.scene.meshcap.metrics_json = json.dumps({"summary": summary, "frames": metrics})
        self.report({"INFO"}, f"MeshCap: overlap {100 * summary['overlap']:.1f}%, volume change "
                    f"{100 * summary['volume_change']:.1f}%")
        return {"FINISHED"}


CLASSES = (MESHCAP_OT_check_capture, MESHCAP_OT_track, MESHCAP_OT_align_scan, MESHCAP_OT_bake,
           MESHCAP_OT_evaluate)


def _stop_track(timeout=10.0):
    """Cancels the running Track and waits up to `timeout` s for it to stop; returns the cache
    it still writes into, else None."""
    if not track_running():
        return None
    _TRACK["job"].cancel()
    _TRACK["job"].join(timeout)
    return _TRACK["cache"] if track_running() else None


@bpy.app.handlers.persistent
def _before_load(_):
    """A Track does not carry over to another file: cancel it (its cache keeps what it did).
    The temporary caches no saved .blend names go with the session (blender/paths.py)."""
    paths.remove_unsaved_caches(keep=_stop_track())


@bpy.app.handlers.persistent
def _after_load(_):
    """Clear the flags a save made during a Track kept: no job of this file runs; tracks of an
    earlier MeshCap get today's display."""
    for scene in bpy.data.scenes:
        track_store.upgrade_display(scene)
        settings = scene.meshcap
        if settings.running:
            settings.running, settings.progress = False, 0.0
            settings.status = "MeshCap: the file was saved while tracking; Track again resumes"


@bpy.app.handlers.persistent
def _before_save(_):
    """Records where each scene's capture folder is relative to the .blend (blender/paths.py)."""
    for scene in bpy.data.scenes:
        paths.remember_capture(scene)


@bpy.app.handlers.persistent
def _after_save(_):
    """A Track made before the first save cached in a temporary folder: move it next to the
    .blend, where the saved file looks for it (not while a Track writes into it). One that
    stays is the saved file's: kept."""
    paths.adopt_pending_caches(track_running())
    paths.keep_saved_caches()


_HANDLERS = (("load_pre", _before_load), ("load_post", _after_load), ("save_pre", _before_save),
             ("save_post", _after_save))


def register():
    for name, handler in _HANDLERS:
        getattr(bpy.app.handlers, name).append(handler)


def unregister():
    for name, handler in _HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if handler in handlers:
            handlers.remove(handler)
    # Disabled, or Blender quits (addon_utils.disable_all): no session of this module goes on.
    paths.remove_unsaved_caches(keep=_stop_track())
