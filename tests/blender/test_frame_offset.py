"""Frame Offset and Cache are in the panels (the README tells the user to set them), the Frame
Range's First and End are each a labelled line (in one row at the default sidebar width both
showed blank), and a bake sets the scene's frame range to the baked frames at the Frame Offset
it baked with."""

import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402
import sample_tracks  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_addon()
from meshcap.blender import panels, track_store  # noqa: E402
from meshcap.core import bake  # noqa: E402


class _Layout:
    """Stands in for a panel's UILayout: records each property drawn as (name, the kinds of the
    layouts it is nested in, its text keyword or None)."""

    def __init__(self, drawn, kinds=()):
        self.drawn, self.kinds = drawn, kinds
        self.use_property_split = self.use_property_decorate = False
        self.active = self.enabled = True

    def prop(self, data, name, **keywords):
        self.drawn.append((name, self.kinds, keywords.get("text")))

    def _child(kind):
        def make(self, *_, **__):
            return _Layout(self.drawn, self.kinds + (kind,))
        return make

    row, column, box, split = _child("row"), _child("column"), _child("box"), _child("split")
    column_flow = grid_flow = _child("column")

    def label(self, **_):
        pass

    def operator(self, *_, **__):
        return self

    def separator(self, **_):
        pass


def _drawn(panel):
    drawn = []
    holder = type("Panel", (), {"layout": _Layout(drawn)})()
    panel.draw(holder, bpy.context)
    return drawn


def _imported():
    bpy.ops.wm.read_homefile(use_empty=True)
    assert bpy.ops.meshcap.import_capture(directory=harness.SAMPLE) == {"FINISHED"}
    assert bpy.ops.meshcap.import_scan(
        filepath=os.path.join(harness.SAMPLE, "scan.obj")) == {"FINISHED"}
    return bpy.context.scene


def test_frame_offset_and_cache_are_drawn():
    _imported()
    assert "frame_offset" in [name for name, _, _ in _drawn(panels.MESHCAP_PT_capture)]
    assert "cache_dir" in [name for name, _, _ in _drawn(panels.MESHCAP_PT_tracking)]


def test_first_and_end_are_labelled_lines_not_one_row():
    _imported()
    drawn = {name: (kinds, text) for name, kinds, text in _drawn(panels.MESHCAP_PT_tracking)}
    for name in ("frame_begin", "frame_end"):
        kinds, text = drawn[name]
        assert "row" not in kinds, (name, kinds)  # side by side they had no room for a label
        assert text != "", name


def test_a_bake_sets_the_scene_range_to_the_baked_frames():
    scene = _imported()
    settings = scene.meshcap
    settings.contour = False  # not what is tested; faster
    truth = sample_tracks.ground_truth(harness.SAMPLE, 12)
    tracks, _ = sample_tracks.make_tracks(truth)
    first = 4  # a Frame Range 4:12
    tracks = {"positions": tracks["positions"][first:], "confidence": tracks["confidence"][first:],
              "frames": tracks["frames"][first:], "selected": tracks["selected"]}
    track_store.store(scene, tracks)
    settings.frame_offset = 101
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    assert (scene.frame_start, scene.frame_end) == (101 + first, 101 + 11)
    # The range's ends play the first and the last baked key.
    keys = settings.scan.data.shape_keys.key_blocks
    for blender_frame, capture_frame in ((scene.frame_start, first), (scene.frame_end, 11)):
        scene.frame_set(blender_frame)
        values = {k.name: k.value for k in keys if bake.is_meshcap_key(k.name)}
        assert values[bake.key_name(capture_frame)] == 1.0, (blender_frame, values)
        assert sum(values.values()) == 1.0, values
    # Back at the default offset, the range follows.
    settings.frame_offset = 1
    assert bpy.ops.meshcap.bake() == {"FINISHED"}
    assert (scene.frame_start, scene.frame_end) == (1 + first, 1 + 11)


harness.run(globals())
