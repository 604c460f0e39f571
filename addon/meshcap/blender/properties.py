"""Settings stored in the .blend: bpy.types.Scene.meshcap."""

import bpy
from bpy.props import IntProperty, PointerProperty, StringProperty


class MeshCapSceneSettings(bpy.types.PropertyGroup):
    capture_dir: StringProperty(
        name="Capture",
        description="Capture folder: calibration.json and cameras/ (see the README)",
        subtype="DIR_PATH",
    )
    capture_cameras: IntProperty(name="Cameras", description="Cameras in the imported capture")
    capture_frames: IntProperty(name="Frames", description="Frames in the imported capture")
    frame_offset: IntProperty(
        name="Frame Offset",
        description="Blender frame of capture frame 0",
        default=1,
    )


CLASSES = (MeshCapSceneSettings,)


def register():
    bpy.types.Scene.meshcap = PointerProperty(type=MeshCapSceneSettings)


def unregister():
    del bpy.types.Scene.meshcap
