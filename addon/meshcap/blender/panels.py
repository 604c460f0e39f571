"""The MeshCap tab in the 3D viewport's sidebar."""

import bpy


class MESHCAP_PT_capture(bpy.types.Panel):
    bl_idname = "MESHCAP_PT_capture"
    bl_label = "Capture"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "MeshCap"

    def draw(self, context):
        settings = context.scene.meshcap
        layout = self.layout
        layout.prop(settings, "capture_dir")
        row = layout.row(align=True)
        row.operator("meshcap.import_capture", icon="CAMERA_DATA")
        row.operator("meshcap.import_scan", icon="IMPORT")
        if settings.capture_cameras:
            layout.label(text=f"{settings.capture_cameras} cameras, "
                         f"{settings.capture_frames} frames")


CLASSES = (MESHCAP_PT_capture,)
