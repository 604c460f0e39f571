"""Align Scan refuses a Frame Range Track refuses, with Track's message, and warns as `meshcap
run` does when the aligned scan's silhouette overlap is below _core.LOW_ALIGNMENT_OVERLAP."""

import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

harness.install_addon()
from meshcap import _core  # noqa: E402


def _scene():
    bpy.ops.wm.read_homefile(use_empty=True)
    settings = bpy.context.scene.meshcap
    assert bpy.ops.meshcap.import_capture(directory=harness.SAMPLE) == {"FINISHED"}
    assert bpy.ops.meshcap.import_scan(
        filepath=os.path.join(harness.SAMPLE, "scan.obj")) == {"FINISHED"}
    return settings


def test_a_frame_range_track_refuses_is_refused_the_same_way():
    settings = _scene()
    settings.use_frame_range = True
    settings.frame_begin, settings.frame_end = 20, 50  # a 24-frame capture
    before = np.array(settings.scan.matrix_world)
    align = harness.error_of(bpy.ops.meshcap.align_scan)
    assert "frame range 20:50" in align and "0:24" in align, align
    assert np.array_equal(np.array(settings.scan.matrix_world), before), "the scan moved"
    track = harness.error_of(bpy.ops.meshcap.track)
    # The same sentence (Track's status adds nothing before it).
    assert align.split("MeshCap: ", 1)[1] == track.split("MeshCap: ", 1)[1], (align, track)
    settings.frame_end = 24
    assert bpy.ops.meshcap.align_scan() == {"FINISHED"}


def test_a_scan_in_millimetres_is_refused_naming_the_object():
    settings = _scene()
    settings.scan.scale = (1000, 1000, 1000)
    align = harness.error_of(bpy.ops.meshcap.align_scan)
    assert f"MeshCap: '{settings.scan.name}': the scan is " in align, align
    assert "it is probably in millimetres: scale it by 0.001" in align, align


_CHILD = """
import bpy, os
capture = {capture!r}
assert bpy.ops.meshcap.import_capture(directory=capture) == {{"FINISHED"}}
assert bpy.ops.meshcap.import_scan(filepath=os.path.join(capture, "scan.obj")) == {{"FINISHED"}}
settings = bpy.context.scene.meshcap
settings.align = {align!r}
settings.scan.location.x += {shift!r}
assert bpy.ops.meshcap.align_scan() == {{"FINISHED"}}
"""


def _align_reports(align, shift):
    """Align Scan's reports in a child Blender (background Blender prints them on stdout)."""
    code = _CHILD.format(capture=harness.SAMPLE, align=align, shift=shift)
    done = subprocess.run([bpy.app.binary_path, "-b", "--factory-startup", "--addons", "meshcap",
                           "--python-exit-code", "1", "--python-expr", code],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr
    return [line for line in done.stdout.splitlines()
            if "MeshCap: aligned" in line or "MeshCap: left where it is" in line]


def test_a_low_overlap_warns_with_the_cli_s_advice():
    assert 0 < _core.LOW_ALIGNMENT_OVERLAP < 1
    reports = _align_reports("pca", 0.0)  # PCA alone scores 0.73 on the sample
    assert len(reports) == 1, reports
    assert reports[0].startswith("Warning: MeshCap: aligned, but the silhouette overlap at "
                                 "capture frame 0 is "), reports
    assert f"below {_core.LOW_ALIGNMENT_OVERLAP:g}" in reports[0], reports
    assert "start the Frame Range where the subject stands as in the scan" in reports[0]
    # Align None only measures: it claims no alignment, and names the one that places the scan.
    kept = _align_reports("none", 0.3)  # kept 30 cm beside the subject
    assert len(kept) == 1, kept
    assert kept[0].startswith("Warning: MeshCap: left where it is (Align None): its silhouette "
                              "overlap at capture frame 0 is "), kept
    assert kept[0].endswith("it is not on the subject, or not the subject's size (world units "
                            "are metres); Align Auto places it"), kept
    in_place = _align_reports("none", 0.0)
    assert len(in_place) == 1 and in_place[0].startswith(
        "Info: MeshCap: left where it is (Align None), silhouette overlap "), in_place
    good = _align_reports("auto", 0.0)
    assert len(good) == 1 and good[0].startswith("Info: MeshCap: aligned, silhouette overlap "), good
    assert float(good[0].rsplit(" ", 1)[1]) >= _core.LOW_ALIGNMENT_OVERLAP, good


harness.run(globals())
