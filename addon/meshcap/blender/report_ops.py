"""Report: the baked animation as a `meshcap run` output folder and its report.html (summary,
overlap per camera, error against ground truth, pictures), opened in the web browser."""

import json
import os
import tempfile

import bpy

from ..core import run_folder
from . import mesh_cache, paths, pipeline_ops, track_store


def report_dir(context):
    """meshcap_report next to the .blend (or in the temp folder), beside the tracking cache."""
    if bpy.data.filepath:
        return bpy.path.abspath("//meshcap_report")
    return os.path.join(tempfile.gettempdir(), "meshcap_report",
                        bpy.path.clean_name(context.scene.name))


class MESHCAP_OT_report(bpy.types.Operator):
    """Write report.html for the evaluated bake (Table 1 row, silhouette overlap per camera,
    error against ground truth when the capture has it, pictures) and open it"""

    bl_idname = "meshcap.report"
    bl_label = "Open Report"
    bl_options = {"REGISTER"}

    open_browser: bpy.props.BoolProperty(
        name="Open", default=True, description="Open the report in the web browser",
        options={"SKIP_SAVE"})

    @classmethod
    def poll(cls, context):
        settings = context.scene.meshcap
        return bool(settings.metrics_json) and pipeline_ops.scan_object(context) is not None

    def execute(self, context):
        settings = context.scene.meshcap
        folder = paths.capture_or_report(context.scene, self)
        if folder is None:
            return {"CANCELLED"}
        obj = pipeline_ops.scan_object(context)
        tracks = track_store.load()
        baked = obj.data.shape_keys is not None or mesh_cache.meshcap_modifier(obj) is not None
        if tracks is None or not baked:
            self.report({"ERROR"}, "MeshCap: track, bake and evaluate first")
            return {"CANCELLED"}
        metrics = json.loads(settings.metrics_json)["frames"]
        V, F = pipeline_ops.scan_arrays(obj)
        out = report_dir(context)
        try:
            vertices = pipeline_ops.baked_world_frames(obj, tracks["frames"])
            run_folder.write_run_folder(out, folder, V, F, vertices, tracks, metrics,
                                        features=settings.trajectories or None,
                                        mean_confidence=settings.mean_confidence or None)
            result = pipeline_ops._native().write_report(out)
        except (ValueError, RuntimeError, KeyError, OSError) as error:
            self.report({"ERROR"}, f"MeshCap: report: {error}")
            return {"CANCELLED"}
        path = result["path"]
        settings.status = f"Report: {path}"
        if self.open_browser and not bpy.app.background:
            bpy.ops.wm.url_open(url="file://" + os.path.abspath(path))
        self.report({"INFO"}, f"MeshCap: wrote {path}")
        return {"FINISHED"}


CLASSES = (MESHCAP_OT_report,)
