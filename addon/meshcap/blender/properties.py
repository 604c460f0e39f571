"""Settings and results stored in the .blend: bpy.types.Scene.meshcap.

Defaults mirror the C++ options (meshcap._core.defaults(); a test keeps them equal)."""

import bpy
from bpy.app.handlers import persistent
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty,
                       StringProperty)

from . import operators


def _follow_frame_offset(settings):
    operators.follow_frame_offset(settings.id_data)


def _is_mesh(self, obj):
    return obj.type == "MESH"


class MeshCapSceneSettings(bpy.types.PropertyGroup):
    # ---- capture
    capture_dir: StringProperty(
        name="Capture",
        description="Capture folder: calibration.json and cameras/ (see the README)",
        subtype="DIR_PATH",
    )
    # Where the capture folder is relative to the .blend (blender/paths.py): a hidden Text whose
    # file path Blender keeps relative and rebases on Save As, and the capture_dir it was
    # recorded for (a Capture typed in since is not replaced by the old folder), and the .blend's
    # folder then (once it has moved, the project's own capture is preferred to the stored one).
    capture_anchor: PointerProperty(type=bpy.types.Text, options={"HIDDEN"})
    capture_recorded: StringProperty(options={"HIDDEN"})
    capture_blend_dir: StringProperty(options={"HIDDEN"})
    capture_cameras: IntProperty(name="Cameras", description="Cameras in the imported capture")
    capture_frames: IntProperty(name="Frames", description="Frames in the imported capture")
    frame_offset: IntProperty(
        name="Frame Offset", default=1, min=0,  # a scene's range starts at frame 0 at least
        update=lambda self, context: _follow_frame_offset(self),
        description="Blender frame of capture frame 0 (the cameras' backgrounds, tracks and "
                    "handles follow it; Bake again after changing it)")
    scan: PointerProperty(
        name="Scan", type=bpy.types.Object, poll=_is_mesh,
        description="The static scan to animate (Import Scan sets it)")

    # ---- tracking (paper section 4)
    t_match: FloatProperty(
        name="T_MATCH", default=0.8, min=0.05, max=1.0,
        description="SIFT nearest/second-nearest descriptor distance ratio a match must stay "
                    "below (lower = stricter; flow fills the gaps, so strict is fine)")
    t_conf: FloatProperty(
        name="T_CONF", default=100.0, min=0.0, soft_max=1000.0, unit="NONE",
        description="Minimum confidence of a 3D position, 1/m: 1 / distance between the two "
                    "viewing rays (100 = rays at most 1 cm apart)")
    t_sil: FloatProperty(
        name="TR_SIL", default=0.3, min=0.0, max=1.0, subtype="FACTOR",
        description="Silhouette consistency: a trajectory is kept when the count of its "
                    "projections inside silhouettes (frames x cameras) exceeds this fraction")
    guided: BoolProperty(
        name="Guided Matching", default=True,
        description="Beyond the paper: only keypoints near a keypoint's epipolar line compete in "
                    "its ratio test, so many more right matches pass. Off: the paper's matching "
                    "over the whole image")
    corners: IntProperty(
        name="Corners", default=4000, min=0, max=20000,
        description="Beyond the paper: up to this many corner keypoints per camera and frame "
                    "beside SIFT's (smooth textures give SIFT few); 0 = SIFT only, the paper's")
    visibility_slack: FloatProperty(
        name="Visibility", default=0.04, min=0.0, soft_max=0.2, subtype="DISTANCE",
        unit="LENGTH",
        description="Beyond the paper: a new match is dropped when the frame's visual hull lies "
                    "between its point and one of its two cameras farther than this from the "
                    "point (a wrong match lands inside the body); 0 = off, the paper's")
    recover_depth: FloatProperty(
        name="Recover Soles", default=0.04, min=0.0, soft_max=0.2, subtype="DISTANCE",
        unit="LENGTH",
        description="Beyond the paper: near the floor, a pixel the colour test missed joins the "
                    "silhouette when its ray runs this far inside the other cameras' visual hull "
                    "(soles and shaded insteps have the floor's colour); 0 = off, the paper's")
    max_fb_error: FloatProperty(
        name="FB Error", default=1.5, min=0.1, soft_max=5.0,
        description="A track ends where the flow's forward-backward error exceeds this many "
                    "pixels (the paper's flow test; 1 px is stricter and gives shorter tracks)")
    flow_subject: BoolProperty(
        name="Subject Flow", default=True,
        description="Beyond the paper: the flow sees only the subject (the background is set to "
                    "grey), so a thin limb is not held back by the still background beside it. "
                    "Off: flow on the whole image, the paper's")
    flow: EnumProperty(
        name="Flow", default="fast",
        items=[("fast", "Fast (DIS)", "OpenCV DIS with variational refinement"),
               ("brox", "Brox 2004", "The paper's warping method: more accurate, slower")],
        description="Dense optical flow that follows every feature through time")
    cache_dir: StringProperty(
        name="Cache", subtype="DIR_PATH",
        description="Tracking cache (re-runs with new thresholds and cancelled runs resume from "
                    "it); empty = meshcap_cache next to the .blend (before the first save, a "
                    "temporary folder, moved there when the .blend is saved)")
    # The temporary cache of a Track made before the .blend was first saved (blender/paths.py).
    cache_pending: StringProperty(options={"HIDDEN"})
    use_frame_range: BoolProperty(
        name="Frame Range", default=False, description="Process only part of the capture")
    frame_begin: IntProperty(name="First", default=0, min=0, description="First capture frame")
    frame_end: IntProperty(
        name="End", default=0, min=0,
        description="Capture frame after the last one processed; 0 = to the capture's end")
    trim: BoolProperty(
        name="Trim Cameras", default=False,
        description="Cameras with different frame counts are cut to the shortest (with a "
                    "warning) instead of rejected")

    # ---- alignment and deformation (paper section 5)
    align: EnumProperty(
        name="Align", default="auto",
        items=[("auto", "Auto", "PCA of the visual hull, sign by silhouette overlap, then ICP"),
               ("pca", "PCA", "PCA only"),
               ("none", "None", "Keep the scan where it is")])
    voxel: FloatProperty(
        name="Voxel", default=0.01, min=0.002, max=0.1, subtype="DISTANCE", unit="LENGTH",
        description="Voxel size of the visual hull used for alignment")
    t_dist: FloatProperty(
        name="T_DIST", default=0.15, min=0.01, max=1.0, subtype="DISTANCE", unit="LENGTH",
        description="Minimum spacing of the trajectories used as deformation constraints (the "
                    "paper: 10-20 cm, 20-50 points on a person)")
    weight: FloatProperty(
        name="Weight", default=10.0, min=0.01, soft_max=100.0,
        description="Positional weight c of the constraints (times their confidence)")
    rigid_iterations: IntProperty(
        name="Rigid Rounds", default=3, min=0, max=100,
        description="Beyond the paper: as-rigid-as-possible rounds after each frame's solve "
                    "(each one-ring keeps its shape; less shrinking at the joints, about 2 ms "
                    "per round on 3k vertices). 0: the paper's solve")
    preserve_volume: BoolProperty(
        name="Keep Volume", default=True,
        description="Beyond the paper: scale each frame's rotated differential coordinates so "
                    "the frame keeps the scan's volume, after the contour fit too (limbs that a "
                    "solve thins are inflated back, everywhere at once; with Contour Fit off, "
                    "the silhouette fit may change it a little)")
    select_over_time: BoolProperty(
        name="Hand-over", default=True,
        description="Beyond the paper: constraints are chosen frame by frame among the "
                    "trajectories known there, so where one ends another takes over. Off: the "
                    "paper's choice, once at the first frame")
    late_tracks: BoolProperty(
        name="Late Tracks", default=True,
        description="Beyond the paper: trajectories that start after the first frame become "
                    "constraints too (attached to the scan through a first pass fitted to the "
                    "silhouettes), so limbs first seen later are driven. Off: the paper's "
                    "method, only trajectories known at the first frame")
    contour: BoolProperty(
        name="Contour Fit", default=True,
        description="Beyond the paper: after each frame's feature solve, pull the mesh's outline "
                    "in every camera onto that camera's silhouette, inwards and outwards (the "
                    "track constraints stay). Off: the paper's method")
    fit: BoolProperty(
        name="Silhouette Fit", default=False,
        description="Beyond the paper: after each frame's feature solve, pull the mesh back into "
                    "that frame's visual hull where it leaves it (limbs no trajectory reached "
                    "follow the silhouettes; volume may change more)")
    fit_weight: FloatProperty(
        name="Fit Weight", default=0.3, min=0.01, soft_max=10.0,
        description="Positional weight of a visual-hull point in the silhouette fit (the "
                    "tracks hold theirs at Weight)")
    bake_mode: EnumProperty(
        name="Bake To", default="SHAPE_KEYS",
        items=[("SHAPE_KEYS", "Shape Keys", "One shape key per frame, keyframed"),
               ("MESH_CACHE", "PC2 + Mesh Cache",
                "A PC2 file played by a Mesh Cache modifier: for very long sequences")],
        description="Where Bake stores the motion (switching removes the other one's MeshCap "
                    "data)")
    pc2_path: StringProperty(
        name="PC2 File", subtype="FILE_PATH",
        description="Point cache of a Mesh Cache bake; // is relative to the .blend; empty = "
                    "//<scan>_meshcap.pc2")

    # ---- results (kept in the .blend)
    trajectories: IntProperty(name="Trajectories")
    selected: IntProperty(name="Constraints")
    mean_confidence: FloatProperty(name="Mean Confidence", description="1/m")
    baked_frames: IntProperty(name="Baked Frames")
    metrics_json: StringProperty(name="Metrics", description="Evaluate's results (JSON)")

    # ---- the running job (not meaningful after reload; SKIP_SAVE does not keep a scene's
    # properties out of the .blend: running is read back on load, status is kept out on save)
    running: BoolProperty(name="Running", options={"SKIP_SAVE"})
    progress: FloatProperty(name="Progress", subtype="PERCENTAGE", min=0, max=100, precision=0,
                            options={"SKIP_SAVE"})
    status: StringProperty(name="Status", options={"SKIP_SAVE"})

    def track_options(self):
        """Keyword options for meshcap._core.track."""
        options = {"t_match": self.t_match, "t_conf": self.t_conf, "t_sil": self.t_sil,
                   "flow": self.flow, "flow_subject": self.flow_subject, "guided": self.guided,
                   "corners": self.corners, "visibility_slack": self.visibility_slack,
                   "max_fb_error": self.max_fb_error, "recover_depth": self.recover_depth,
                   "trim": self.trim}
        if self.use_frame_range:
            options["frames"] = self.frame_range()
        return options

    def frame_range(self):
        """(first, end) for the native calls: End 0 is the capture's end (-1 there)."""
        return (self.frame_begin, self.frame_end if self.frame_end > 0 else -1)

    def deform_options(self):
        """The deformer's own options (the bake's and the re-solve's)."""
        return {"weight": self.weight, "rigid_iterations": self.rigid_iterations,
                "preserve_volume": self.preserve_volume}

    def pipeline_options(self):
        """Keyword options for meshcap._core (run, align_scan, deform_tracks)."""
        options = {"t_match": self.t_match, "t_conf": self.t_conf, "t_sil": self.t_sil,
                   "flow": self.flow, "flow_subject": self.flow_subject,
                   "recover_depth": self.recover_depth, "align": self.align,
                   "voxel": self.voxel,
                   "t_dist": self.t_dist, **self.deform_options(), "fit": self.fit,
                   "fit_weight": self.fit_weight, "contour": self.contour,
                   "late_tracks": self.late_tracks, "select_over_time": self.select_over_time,
                   # After Track every step works on tracked frames, which every camera has:
                   # an uneven capture tracked with Trim Cameras stays usable if it is unticked.
                   "trim": True}
        if self.use_frame_range:
            options["frame_range"] = self.frame_range()
        return options


CLASSES = (MeshCapSceneSettings,)

# What the session just did (group, property): a reopened file showed "tracked in 38.8 s" as if
# it were news. Kept out of the saved file, and back in the session once it is written.
SESSION_ONLY = (("meshcap", "status"), ("meshcap_edit", "last_solve_frames"),
                ("meshcap_edit", "last_solve_ms"))
_SAVING = {}


@persistent
def _before_save(_):
    _SAVING.clear()
    for scene in bpy.data.scenes:
        for group, name in SESSION_ONLY:
            settings = getattr(scene, group, None)
            if settings is not None and settings.is_property_set(name):
                _SAVING[scene.name, group, name] = getattr(settings, name)
                settings.property_unset(name)


@persistent
def _after_save(_):
    for (scene_name, group, name), value in _SAVING.items():
        scene = bpy.data.scenes.get(scene_name)
        settings = getattr(scene, group, None) if scene is not None else None
        # One set during the save (a cache that could not move says so) is newer: kept.
        if settings is not None and not settings.is_property_set(name):
            setattr(settings, name, value)
    _SAVING.clear()


@persistent
def _after_load(_):
    """A file saved before they were kept out still holds them: cleared. Not in a file saved
    mid-Track: the load handler after this one says so in the status."""
    for scene in bpy.data.scenes:
        if scene.meshcap.running:
            continue
        for group, name in SESSION_ONLY:
            settings = getattr(scene, group, None)
            if settings is not None:
                settings.property_unset(name)


_HANDLERS = (("save_pre", _before_save), ("save_post", _after_save), ("load_post", _after_load))


def register():
    bpy.types.Scene.meshcap = PointerProperty(type=MeshCapSceneSettings)
    for event, handler in _HANDLERS:
        getattr(bpy.app.handlers, event).insert(0, handler)  # load: before pipeline_ops' own


def unregister():
    for event, handler in _HANDLERS:
        handlers = getattr(bpy.app.handlers, event)
        if handler in handlers:
            handlers.remove(handler)
    del bpy.types.Scene.meshcap
