"""What the MeshCap panels show: the Tracking panel's progress line is readable (it was cut to
'MeshCap:...' beside '16.67%'), a status reporting a finished step does not come back when the
file is reopened, and counts of one read in the singular. The panels are drawn into a recording
layout, as Blender would draw them (headless Blender draws no UI)."""

import os
import sys
import tempfile
from types import SimpleNamespace

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

import bpy  # noqa: E402

harness.install_addon()
from meshcap.blender import panels  # noqa: E402
from meshcap.core import jobs  # noqa: E402

WORK = tempfile.mkdtemp(prefix="meshcap_panel_")
SIDEBAR = 260  # [px] the sidebar's width in Blender's default layout, about


class _Layout:
    """Records what a panel draws: ("label" | "prop" | "operator", text) in order."""

    def __init__(self, drawn):
        self.drawn = drawn

    def column(self, **_):
        return _Layout(self.drawn)

    row = box = column

    def label(self, text="", icon="NONE"):
        self.drawn.append(("label", text))

    def prop(self, data, name, text=None, **_):
        self.drawn.append(("prop", name, text))

    def operator(self, name, text=None, **_):
        self.drawn.append(("operator", name, text))
        return SimpleNamespace()


def _draw(panel, width=SIDEBAR):
    drawn = []
    # Headless Blender's UI scale is 0: the default, 1.
    preferences = SimpleNamespace(system=SimpleNamespace(ui_scale=1.0))
    context = SimpleNamespace(scene=bpy.context.scene, region=SimpleNamespace(width=width),
                              preferences=preferences)
    panel.draw(SimpleNamespace(layout=_Layout(drawn)), context)
    return drawn


def _labels(drawn):
    return [entry[1] for entry in drawn if entry[0] == "label"]


def test_the_progress_line_shows_stage_camera_and_frame_and_a_whole_percentage():
    settings = bpy.context.scene.meshcap
    settings.running, settings.progress = True, 16.67
    settings.status = jobs.describe("optical flow", "cam03", 17, 0.1667)
    try:
        drawn = _draw(panels.MESHCAP_PT_tracking)
    finally:
        settings.running = False
    labels = _labels(drawn)
    shown = " ".join(labels)
    assert "optical flow · camera cam03 · frame 17" in shown, labels
    assert not any(text.startswith("MeshCap:") for text in labels), labels
    assert "(17%)" not in shown, labels  # the bar gives it
    # The bar has no name to cut, and the line fits the sidebar (panels' 6.5 px a character).
    assert ("prop", "progress", "") in drawn, drawn
    assert all(len(text) * 6.5 <= SIDEBAR - 30 for text in labels), labels
    assert settings.bl_rna.properties["progress"].precision == 0


def test_a_finished_steps_status_is_shown_without_the_prefix():
    settings = bpy.context.scene.meshcap
    settings.status = "MeshCap: tracked in 38.8 s"
    assert "tracked in 38.8 s" in _labels(_draw(panels.MESHCAP_PT_tracking))
    assert panels.panel_text("MeshCap: features · camera cam00 (5%)") == "features · camera cam00"
    settings.status = ""


def test_a_finished_steps_status_does_not_come_back_on_reopening():
    settings = bpy.context.scene.meshcap
    settings.status = "MeshCap: tracked in 38.8 s"
    path = os.path.join(WORK, "tracked.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    assert bpy.context.scene.meshcap.status == "MeshCap: tracked in 38.8 s"  # still this session's
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=path)
    settings = bpy.context.scene.meshcap
    assert settings.status == "", settings.status
    assert not any("tracked in" in text for text in _labels(_draw(panels.MESHCAP_PT_tracking)))
    # A file saved before the status was kept out of it holds one: cleared on opening.
    from meshcap.blender import properties
    settings.status = "MeshCap: tracked in 38.8 s"
    bpy.app.handlers.save_pre.remove(properties._before_save)
    try:
        bpy.ops.wm.save_as_mainfile(filepath=path)
    finally:
        bpy.app.handlers.save_pre.insert(0, properties._before_save)
    bpy.ops.wm.open_mainfile(filepath=path)
    settings = bpy.context.scene.meshcap
    assert settings.status == "", settings.status
    # Saved during a Track, the file still says so when reopened.
    settings.running, settings.status = True, jobs.describe("features", "cam01", 3, 0.2)
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    settings = bpy.context.scene.meshcap
    assert not settings.running and "saved while tracking" in settings.status, settings.status


def test_counts_of_one_are_singular_in_the_panels():
    from meshcap.core import bake
    settings = bpy.context.scene.meshcap
    bpy.ops.mesh.primitive_cube_add()
    settings.scan = bpy.context.active_object
    settings.scan.shape_key_add(name="Basis")
    settings.scan.shape_key_add(name=bake.key_name(0))
    settings.capture_cameras, settings.capture_frames = 1, 1
    settings.trajectories, settings.mean_confidence = 1, 250.0
    settings.baked_frames, settings.selected = 1, 1
    assert "1 camera, 1 frame" in _labels(_draw(panels.MESHCAP_PT_capture))
    assert "Capture Folder:" in _labels(_draw(panels.MESHCAP_PT_capture))  # not cut to "Capt..."
    assert "1 trajectory, 250 1/m" in _labels(_draw(panels.MESHCAP_PT_tracking))
    assert "1 frame, 1 constraint" in _labels(_draw(panels.MESHCAP_PT_deform))
    settings.capture_cameras, settings.baked_frames, settings.selected = 8, 24, 54
    assert "8 cameras, 1 frame" in _labels(_draw(panels.MESHCAP_PT_capture))
    assert "24 frames, 54 constraints" in _labels(_draw(panels.MESHCAP_PT_deform))
    # A new scan, not baked yet, shows no bake of another's.
    bpy.ops.mesh.primitive_cube_add()
    settings.scan = bpy.context.active_object
    assert not [t for t in _labels(_draw(panels.MESHCAP_PT_deform)) if "constraints" in t]


harness.run(dict(globals()))
