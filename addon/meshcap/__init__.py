# SPDX-License-Identifier: GPL-3.0-or-later
"""MeshCap: animate a static 3D scan from multi-view video (de Aguiar et al.).

The package imports without Blender: `meshcap.core` (bpy-free logic) and `meshcap._core` (the
compiled C++ core) are usable from any Python 3.11. Only `meshcap.blender` needs bpy, and it is
imported when Blender calls register().
"""

bl_info = {
    "name": "MeshCap",
    "author": "MeshCap developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > MeshCap",
    "description": "Marker-less multi-view capture that animates a static scan as shape keys",
    "category": "Animation",
    "doc_url": "",
}


def register():
    from . import blender

    blender.register()


def unregister():
    from . import blender

    blender.unregister()
