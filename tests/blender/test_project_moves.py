"""A MeshCap project folder (.blend, capture, tracking cache) moved or copied elsewhere keeps
working: the capture is found where it is relative to the .blend (after a first save and a Save As
too), a capture missing everywhere is reported with the folders tried, a Track made before the
first save has its cache moved next to the .blend, and a new Track leaves no node groups behind.
A copied project uses its own capture while the original is still there, and the temporary cache
of a session never saved goes with it."""

import json
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

import addon_utils  # noqa: E402
import bpy  # noqa: E402

harness.install_addon()
from meshcap.blender import paths, pipeline_ops  # noqa: E402
from meshcap.core import jobs  # noqa: E402

WORK = tempfile.mkdtemp(prefix="meshcap_moves_")
FRAMES = 4  # of the sample's 24: tracking them takes a few seconds


def _small_capture(folder):
    """The sample's 8 cameras over its first FRAMES frames, with plates and the scan."""
    with open(os.path.join(harness.SAMPLE, "calibration.json")) as f:
        calibration = json.load(f)
    os.makedirs(os.path.join(folder, "backgrounds"))
    with open(os.path.join(folder, "calibration.json"), "w") as f:
        json.dump(calibration, f)
    for camera in calibration["cameras"]:
        name = camera["name"]
        os.makedirs(os.path.join(folder, "cameras", name))
        for frame in range(FRAMES):
            shutil.copy(os.path.join(harness.SAMPLE, "cameras", name, f"{frame:06d}.jpg"),
                        os.path.join(folder, "cameras", name))
        shutil.copy(os.path.join(harness.SAMPLE, "backgrounds", f"{name}.png"),
                    os.path.join(folder, "backgrounds"))
    for name in ("scan.obj", "scan.mtl", "scan_texture.jpg"):
        shutil.copy(os.path.join(harness.SAMPLE, name), folder)
    return folder


def test_capture_is_found_where_it_is_relative_to_the_moved_blend():
    project = os.path.join(WORK, "project")
    capture = _small_capture(os.path.join(project, "capture"))
    bpy.ops.wm.read_homefile(use_empty=True)
    settings = bpy.context.scene.meshcap
    settings.cache_dir = os.path.join(WORK, "cache_a")
    assert bpy.ops.meshcap.import_capture(directory=capture) == {"FINISHED"}
    assert bpy.ops.meshcap.import_scan(filepath=os.path.join(capture, "scan.obj")) == {"FINISHED"}
    # The first save of a new file, then a Save As into a subfolder: Blender's save handlers are
    # not told where the file goes, so both must still record the capture's place.
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(project, "shot.blend"))
    assert bpy.context.scene.meshcap.capture_dir == capture  # the stored path stays absolute
    os.makedirs(os.path.join(project, "versions"))
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(project, "versions", "shot_v2.blend"))

    # The whole folder copied elsewhere, the original gone.
    moved = os.path.join(WORK, "elsewhere", "project")
    shutil.copytree(project, moved)
    os.rename(project, project + "_gone")
    moved_capture = os.path.join(moved, "capture")
    bpy.ops.wm.open_mainfile(filepath=os.path.join(moved, "shot.blend"))
    scene = bpy.context.scene
    assert scene.meshcap.capture_dir == capture  # as saved: it is the operators that look
    assert paths.find_capture(scene) == (moved_capture, capture)
    assert bpy.ops.meshcap.align_scan() == {"FINISHED"}  # reads the capture's silhouettes
    # The stored path is the new one now (the user is told once: it is found from then on).
    assert scene.meshcap.capture_dir == moved_capture
    assert paths.find_capture(scene) == (moved_capture, None)

    bpy.ops.wm.open_mainfile(filepath=os.path.join(moved, "versions", "shot_v2.blend"))
    assert paths.find_capture(bpy.context.scene) == (moved_capture, capture)
    assert bpy.ops.meshcap.align_scan() == {"FINISHED"}
    bpy.ops.wm.save_mainfile()  # saved once found: the stored path is the new one
    bpy.ops.wm.open_mainfile(filepath=os.path.join(moved, "versions", "shot_v2.blend"))
    assert bpy.context.scene.meshcap.capture_dir == moved_capture

    # Missing in both places: the error names both folders, nothing raises past the operator.
    os.rename(moved_capture, moved_capture + "_gone")
    bpy.ops.wm.open_mainfile(filepath=os.path.join(moved, "shot.blend"))
    for operator in (bpy.ops.meshcap.align_scan, bpy.ops.meshcap.track):
        message = harness.error_of(operator)
        assert f"no capture folder at '{capture}' nor at '{moved_capture}'" in message, message
    # A Capture typed in since is not replaced by the recorded folder: only it is named.
    os.rename(moved_capture + "_gone", moved_capture)
    bpy.context.scene.meshcap.capture_dir = os.path.join(WORK, "typo")
    message = harness.error_of(bpy.ops.meshcap.align_scan)
    assert f"no capture folder at '{os.path.join(WORK, 'typo')}' (Import" in message, message


def test_a_copied_project_uses_its_own_capture_while_the_original_is_there():
    original = os.path.join(WORK, "copies", "p1")
    capture = _small_capture(os.path.join(original, "capture"))
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.context.scene.meshcap.cache_dir = os.path.join(WORK, "cache_copies")
    assert bpy.ops.meshcap.import_capture(directory=capture) == {"FINISHED"}
    assert bpy.ops.meshcap.import_scan(filepath=os.path.join(capture, "scan.obj")) == {"FINISHED"}
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(original, "shot.blend"))

    # Copied, the original still there: the copy's steps read the copy's capture.
    copy = os.path.join(WORK, "copies", "p2")
    shutil.copytree(original, copy)
    own = os.path.join(copy, "capture")
    bpy.ops.wm.open_mainfile(filepath=os.path.join(copy, "shot.blend"))
    scene = bpy.context.scene
    assert paths.find_capture(scene) == (own, capture)
    reports = []
    assert paths.capture_folder(scene, lambda kind, text: reports.append((kind, text))) == own
    assert len(reports) == 1 and reports[0][0] == {"INFO"}, reports
    assert f"using its own capture folder '{own}'" in reports[0][1], reports
    assert scene.meshcap.capture_dir == own
    assert paths.find_capture(scene) == (own, None)  # told once
    # Saved before any step read the capture: the save takes the copy's own too, and the Text
    # stays inside the project (it was rewritten to '//../p1/capture').
    bpy.ops.wm.open_mainfile(filepath=os.path.join(copy, "shot.blend"))
    bpy.ops.wm.save_mainfile()
    settings = bpy.context.scene.meshcap
    assert settings.capture_dir == own
    assert settings.capture_anchor.filepath == "//capture", settings.capture_anchor.filepath
    # The original is untouched by all this.
    bpy.ops.wm.open_mainfile(filepath=os.path.join(original, "shot.blend"))
    assert paths.find_capture(bpy.context.scene) == (capture, None)

    # The original gone: the copy goes on.
    os.rename(original, original + "_gone")
    bpy.ops.wm.open_mainfile(filepath=os.path.join(copy, "shot.blend"))
    assert paths.find_capture(bpy.context.scene) == (own, None)
    assert bpy.ops.meshcap.align_scan() == {"FINISHED"}

    # A Capture the user sets is theirs, even the original's: it is kept and saved.
    os.rename(original + "_gone", original)
    bpy.context.scene.meshcap.capture_dir = capture
    assert paths.find_capture(bpy.context.scene) == (capture, None)
    bpy.ops.wm.save_mainfile()
    bpy.ops.wm.open_mainfile(filepath=os.path.join(copy, "shot.blend"))
    assert paths.find_capture(bpy.context.scene) == (capture, None)


def _cache_files(folder):
    """{relative path: modification time} of every file in a cache folder."""
    found = {}
    for root, _, names in os.walk(folder):
        for name in names:
            path = os.path.join(root, name)
            found[os.path.relpath(path, folder)] = os.stat(path).st_mtime_ns
    return found


def _datablock_counts():
    return {name: len(getattr(bpy.data, name)) for name in
            ("node_groups", "objects", "meshes", "materials", "shape_keys")}


def _tracked_unsaved_scene(capture):
    """A new, unsaved file whose capture is tracked with the default cache."""
    bpy.ops.wm.read_homefile(use_empty=True)
    settings = bpy.context.scene.meshcap
    settings.capture_dir = capture
    assert settings.cache_dir == ""  # the default: next to the .blend once it is saved
    assert bpy.ops.meshcap.track() == {"FINISHED"}
    temporary = paths.cache_dir(bpy.context.scene)
    assert os.path.isfile(os.path.join(temporary, "cache.json")), temporary
    return settings, temporary


def test_a_cache_made_before_the_first_save_moves_next_to_the_blend():
    capture = _small_capture(os.path.join(WORK, "cache_capture"))
    settings, temporary = _tracked_unsaved_scene(capture)
    assert settings.trajectories > 0
    before = _cache_files(temporary)
    counts = _datablock_counts()

    folder = os.path.join(WORK, "cached_project")
    os.makedirs(folder)
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(folder, "shot.blend"))
    cache = os.path.join(folder, "meshcap_cache")
    assert pipeline_ops.cache_dir(bpy.context) == cache
    assert _cache_files(cache) == before  # all of it, untouched
    assert not os.path.exists(temporary)  # moved, not copied and left behind
    settings = bpy.context.scene.meshcap
    assert settings.cache_pending == ""

    # Tracking again finds the tracks of before the save: only the 3D step runs (a stricter
    # T_CONF), and the features and 2D tracks on disk are not rewritten.
    options = dict(settings.track_options(), cache_dir=cache)
    assert pipeline_ops._native().track(capture, **options)["stats"]["resumed"]
    settings.t_conf = 2 * settings.t_conf
    assert bpy.ops.meshcap.track() == {"FINISHED"}
    after = _cache_files(cache)
    assert {k: v for k, v in after.items() if k.startswith("features")} == {
        k: v for k, v in before.items() if k.startswith("features")}
    # The new Track replaced the old one's tracks object, mesh, keys and point-display nodes.
    assert _datablock_counts() == counts, (_datablock_counts(), counts)
    assert bpy.ops.meshcap.track() == {"FINISHED"}
    assert _datablock_counts() == counts, (_datablock_counts(), counts)


def test_a_cache_stays_in_use_where_it_cannot_move_yet():
    capture = os.path.join(WORK, "cache_capture")

    # Saved while a Track writes into it: it moves when the Track ends (or on the next save).
    settings, temporary = _tracked_unsaved_scene(capture)
    folder = os.path.join(WORK, "saved_while_tracking")
    os.makedirs(folder)

    class Running:
        state = jobs.Job.RUNNING

    job = pipeline_ops._TRACK["job"]
    pipeline_ops._TRACK["job"] = Running()
    try:
        bpy.ops.wm.save_as_mainfile(filepath=os.path.join(folder, "shot.blend"))
    finally:
        pipeline_ops._TRACK["job"] = job
    assert not os.path.exists(os.path.join(folder, "meshcap_cache"))
    assert pipeline_ops.cache_dir(bpy.context) == temporary
    bpy.ops.wm.save_mainfile()
    assert pipeline_ops.cache_dir(bpy.context) == os.path.join(folder, "meshcap_cache")
    assert not os.path.exists(temporary)

    # Saved into a folder that has a meshcap_cache already (another .blend's): nothing is
    # overwritten, the Track's own cache stays in use and the panel says why.
    settings, temporary = _tracked_unsaved_scene(capture)
    folder = os.path.join(WORK, "occupied")
    other = os.path.join(folder, "meshcap_cache")
    os.makedirs(other)
    with open(os.path.join(other, "cache.json"), "w") as f:
        f.write("{}\n")
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(folder, "shot.blend"))
    settings = bpy.context.scene.meshcap
    assert os.listdir(other) == ["cache.json"]
    assert pipeline_ops.cache_dir(bpy.context) == temporary
    assert "stays in" in settings.status and other in settings.status, settings.status
    assert bpy.ops.meshcap.track() == {"FINISHED"}  # resumes from it
    assert os.listdir(other) == ["cache.json"]
    # The finished Track's message keeps saying why (its end tries to move the cache again).
    assert settings.status.startswith("MeshCap: tracked in "), settings.status
    assert "stays in" in settings.status and other in settings.status, settings.status
    # The saved .blend names it: a new file leaves it alone.
    bpy.ops.wm.read_homefile(use_empty=True)
    assert os.path.isdir(temporary)
    bpy.ops.wm.open_mainfile(filepath=os.path.join(folder, "shot.blend"))
    assert pipeline_ops.cache_dir(bpy.context) == temporary
    shutil.rmtree(temporary)


def _unsaved_cache():
    """A new, unsaved file and the temporary cache a Track there makes first, with a file."""
    bpy.ops.wm.read_homefile(use_empty=True)
    folder = pipeline_ops.cache_dir(bpy.context)
    assert folder.startswith(tempfile.gettempdir()), folder
    with open(os.path.join(folder, "cache.json"), "w") as f:
        f.write("{}\n")
    return folder


def test_the_temporary_cache_of_a_session_never_saved_goes_with_it():
    # File > New, File > Open: the session's data goes, its cache too.
    temporary = _unsaved_cache()
    bpy.ops.wm.read_homefile(use_empty=True)
    assert not os.path.exists(temporary)
    temporary = _unsaved_cache()
    folder = os.path.join(WORK, "another")
    os.makedirs(folder)
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(folder, "other.blend"))  # adopts it
    assert not os.path.exists(temporary)
    temporary = _unsaved_cache()
    bpy.ops.wm.open_mainfile(filepath=os.path.join(folder, "other.blend"))
    assert not os.path.exists(temporary)

    # A Save Copy names it: kept, and the copy finds it.
    temporary = _unsaved_cache()
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(folder, "copy.blend"), copy=True)
    assert bpy.data.filepath == ""
    bpy.ops.wm.read_homefile(use_empty=True)
    assert os.path.isdir(temporary)
    bpy.ops.wm.open_mainfile(filepath=os.path.join(folder, "copy.blend"))
    assert paths.cache_dir(bpy.context.scene) == temporary
    shutil.rmtree(temporary)

    # A Track that does not stop when cancelled keeps the cache it writes into.
    temporary = _unsaved_cache()

    class Stuck:
        state = jobs.Job.RUNNING

        def cancel(self):
            pass

        def join(self, timeout=None):
            return self.state

    saved = dict(pipeline_ops._TRACK)
    pipeline_ops._TRACK.update(job=Stuck(), cache=temporary)
    try:
        bpy.ops.wm.read_homefile(use_empty=True)
    finally:
        pipeline_ops._TRACK.update(saved)
    assert os.path.isdir(temporary)
    bpy.ops.wm.read_homefile(use_empty=True)  # stopped since: it goes
    assert not os.path.exists(temporary)

    # Disabled (Blender quitting disables every add-on): the same.
    temporary = _unsaved_cache()
    addon_utils.disable("meshcap", default_set=True)
    try:
        assert not os.path.exists(temporary)
    finally:
        addon_utils.enable("meshcap", default_set=True)


harness.run(dict(globals()))
