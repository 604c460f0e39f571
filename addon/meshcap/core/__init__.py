"""Blender-free logic of the add-on: conversions, validation and planning (tested without bpy)."""
