"""The MeshCap tab in the 3D viewport's sidebar, in the pipeline's order."""

import json
import re
import textwrap

import bpy

from ..core import bake
from ..core.text import count
from . import mesh_cache, paths


class _MeshCapPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "MeshCap"


def _whole_width(layout):
    """A line whose field holds its own name: beside a split, long names were cut."""
    line = layout.column()
    line.use_property_split = False
    return line


def _wrapped_label(layout, context, text, icon="NONE"):
    """A message on as many lines as the sidebar's width needs: one label cut it off."""
    # About 6.5 px a character of the UI font at scale 1; the region's width includes margins.
    width = max(20, int((context.region.width - 30) / (6.5 * context.preferences.system.ui_scale)))
    column = layout.column(align=True)
    for n, line in enumerate(textwrap.wrap(text, width) or [""]):
        column.label(text=line, icon=icon if n == 0 else "BLANK1" if icon != "NONE" else "NONE")


def panel_text(status):
    """A status as the panel shows it: the tab says MeshCap already, and a progress line's
    percentage is the bar's."""
    return re.sub(r" \(\d+%\)$", "", status.removeprefix("MeshCap: "))


def _carries_bake(scan):
    """Whether the scan holds MeshCap's keys or Mesh Cache modifier."""
    if scan is None or scan.type != "MESH":
        return False
    if mesh_cache.meshcap_modifier(scan) is not None:
        return True
    keys = scan.data.shape_keys
    return keys is not None and any(bake.is_meshcap_key(k.name) for k in keys.key_blocks)


class MESHCAP_PT_capture(_MeshCapPanel, bpy.types.Panel):
    bl_idname = "MESHCAP_PT_capture"
    bl_label = "Capture"

    def draw(self, context):
        settings = context.scene.meshcap
        layout = self.layout
        # Its label above the field: beside it, at the default width, it read "Capt...".
        layout.label(text="Capture Folder:")
        layout.prop(settings, "capture_dir", text="")
        if settings.capture_dir:
            try:
                folder, moved_from = paths.find_capture(context.scene)
                if moved_from is not None:  # the next step that reads it takes it
                    layout.label(text=f"Moved: found at {folder}", icon="INFO")
            except paths.CaptureMissing:
                layout.label(text="Capture folder not found", icon="ERROR")
        layout.prop(settings, "trim")
        layout.prop(settings, "frame_offset")  # Import Capture and Bake place frames with it
        # One a line: side by side, at the default width, both names were cut.
        column = layout.column(align=True)
        column.operator("meshcap.import_capture", icon="CAMERA_DATA")
        column.operator("meshcap.import_scan", icon="IMPORT")
        layout.operator("meshcap.check_capture", icon="VIEWZOOM")
        layout.operator("meshcap.convert_calibration", icon="FILE_REFRESH")
        layout.prop(settings, "scan")
        if settings.capture_cameras:
            layout.label(text=f"{count(settings.capture_cameras, 'camera')}, "
                         f"{count(settings.capture_frames, 'frame')}", icon="INFO")


class MESHCAP_PT_tracking(_MeshCapPanel, bpy.types.Panel):
    bl_idname = "MESHCAP_PT_tracking"
    bl_label = "Tracking"
    bl_parent_id = "MESHCAP_PT_capture"

    def draw(self, context):
        settings = context.scene.meshcap
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False  # settings, not animated: their room goes to labels
        column = layout.column(align=True)
        column.prop(settings, "t_match")
        column.prop(settings, "t_conf")  # "(1/m)" cut it at the default width; the tooltip says
        column.prop(settings, "t_sil")
        layout.prop(settings, "corners")
        layout.prop(settings, "visibility_slack")
        _whole_width(layout).prop(settings, "recover_depth")
        layout.prop(settings, "max_fb_error")
        layout.prop(settings, "flow")
        # Check boxes across the whole width: beside a split their names were cut.
        flags = layout.column(align=True)
        flags.use_property_split = False
        flags.prop(settings, "guided")
        flags.prop(settings, "flow_subject")
        # One labelled field a line: in one row, at the default width, both showed blank.
        frames = layout.column(align=True, heading="Frames")
        frames.prop(settings, "use_frame_range", text="Range")
        sub = frames.column(align=True)
        sub.active = settings.use_frame_range
        sub.prop(settings, "frame_begin")
        sub.prop(settings, "frame_end")
        layout.prop(settings, "cache_dir")
        if settings.running:
            # Its own lines: as the bar's name it was cut to 'MeshCap:...'.
            _wrapped_label(layout, context, panel_text(settings.status) or "Tracking")
            _whole_width(layout).prop(settings, "progress", text="", slider=True)
            layout.label(text="Esc cancels", icon="CANCEL")
        else:
            layout.operator("meshcap.track", icon="TRACKING")
            if settings.status:
                _wrapped_label(layout, context, panel_text(settings.status))
        if settings.trajectories:
            layout.label(text=f"{count(settings.trajectories, 'trajectory', 'trajectories')}, "
                         f"{settings.mean_confidence:.0f} 1/m", icon="OUTLINER_OB_POINTCLOUD")


class MESHCAP_PT_deform(_MeshCapPanel, bpy.types.Panel):
    bl_idname = "MESHCAP_PT_deform"
    bl_label = "Scan and Bake"
    bl_parent_id = "MESHCAP_PT_capture"

    def draw(self, context):
        settings = context.scene.meshcap
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(settings, "align")
        layout.prop(settings, "voxel")
        layout.operator("meshcap.align_scan", icon="ORIENTATION_GLOBAL")
        layout.prop(settings, "t_dist")
        layout.prop(settings, "weight")
        _whole_width(layout).prop(settings, "rigid_iterations")
        flags = layout.column(align=True)  # across the width, as in Tracking
        flags.use_property_split = False
        for name in ("preserve_volume", "late_tracks", "select_over_time", "contour", "fit"):
            flags.prop(settings, name)
        if settings.fit:
            layout.prop(settings, "fit_weight")
        layout.prop(settings, "bake_mode")
        if settings.bake_mode == "MESH_CACHE":
            layout.prop(settings, "pc2_path")
        layout.operator("meshcap.bake", icon="SHAPEKEY_DATA")
        if settings.baked_frames and _carries_bake(settings.scan):  # not a new scan's
            layout.label(text=f"{count(settings.baked_frames, 'frame')}, "
                         f"{count(settings.selected, 'constraint')}",
                         icon="CHECKMARK")


class MESHCAP_PT_results(_MeshCapPanel, bpy.types.Panel):
    bl_idname = "MESHCAP_PT_results"
    bl_label = "Evaluate"
    bl_parent_id = "MESHCAP_PT_capture"

    def draw(self, context):
        settings = context.scene.meshcap
        layout = self.layout
        layout.operator("meshcap.evaluate", icon="VIEWZOOM")
        if not settings.metrics_json:
            return
        summary = json.loads(settings.metrics_json)["summary"]
        column = layout.column(align=True)
        column.label(text=f"Silhouette overlap: {100 * summary['overlap']:.1f}%")
        column.label(text=f"Volume change: {100 * summary['volume_change']:.1f}%")
        column.label(text=f"Triangle quality: {summary['triangle_quality']:.3f} "
                     f"(change {summary['triangle_quality_change']:.3f})")
        layout.operator("meshcap.report", icon="URL")


CLASSES = (MESHCAP_PT_capture, MESHCAP_PT_tracking, MESHCAP_PT_deform, MESHCAP_PT_results)
