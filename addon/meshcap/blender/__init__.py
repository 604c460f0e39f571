"""The thin Blender layer: properties, operators and panels that translate between Blender data
and meshcap.core / meshcap._core. Only this package imports bpy."""

import bpy

from . import handles, operators, panels, pipeline_ops, properties, report_ops, track_store

_CLASSES = (
    *properties.CLASSES,
    *operators.CLASSES,
    *pipeline_ops.CLASSES,
    *report_ops.CLASSES,
    *panels.CLASSES,
    *handles.CLASSES,
)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    properties.register()
    track_store.register()
    handles.register()
    pipeline_ops.register()


def unregister():
    pipeline_ops.unregister()
    handles.unregister()
    track_store.unregister()
    properties.unregister()
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
