"""Where the capture folder and the tracking cache are once the .blend has moved.

The capture. Scene.meshcap.capture_dir holds the folder as an absolute path. Blender rebases the
file paths of its own data (images, texts, caches) when a .blend is saved elsewhere, not custom
string properties, and Blender 3.4's save handlers are not told where the file goes. So the
folder is also the file path of a hidden Text (".MeshCap Capture", Scene.meshcap.capture_anchor):
Blender makes that path relative on the first save (the default "Relative Paths" preference)
and rebases it on Save As ("Remap Relative"), as it does for the cameras' background images.
find_capture() uses capture_dir where it exists, else that path against where the .blend is now.

The cache. Before the .blend is first saved, Track caches in a new temporary folder
(Scene.meshcap.cache_pending); on save it is moved to meshcap_cache next to the .blend, where
the cache of a saved .blend is, unless a Track is running (it moves when that Track ends) or
that folder already exists (then the temporary one stays in use: nothing is overwritten).
"""

import os
import shutil
import tempfile

import bpy

ANCHOR_NAME = ".MeshCap Capture"  # a leading dot hides it from Blender's data-block menus
ANCHOR_TEXT = ("MeshCap keeps this text's file path on the capture folder, so that Blender keeps "
               "it relative to the .blend: the capture is found again after the project moves.\n")
CACHE_NAME = "meshcap_cache"


class CaptureMissing(ValueError):
    """No capture folder where capture_dir says nor where it was relative to the .blend."""


def _normal(path):
    return os.path.normpath(bpy.path.abspath(path)) if path else ""


def find_capture(scene):
    """(folder, moved_from): the capture folder, and the stored folder it replaces when it was
    found through its place relative to the .blend (else None). Changes nothing; CaptureMissing
    names every folder tried."""
    settings = scene.meshcap
    if not settings.capture_dir:
        raise CaptureMissing("no capture folder is set (Import Capture)")
    stored = _normal(settings.capture_dir)
    if os.path.isdir(stored):
        return stored, None
    tried = [stored]
    anchor = settings.capture_anchor
    # Only for the folder it was recorded with: a Capture typed in since is not second-guessed.
    if (anchor is not None and anchor.filepath and settings.capture_recorded == settings.capture_dir
            and (bpy.data.filepath or not anchor.filepath.startswith("//"))):
        relative = _normal(anchor.filepath)
        if os.path.isdir(relative):
            return relative, stored
        if relative not in tried:
            tried.append(relative)
    if len(tried) == 1:
        raise CaptureMissing(f"no capture folder at '{stored}' (Import Capture)")
    raise CaptureMissing(f"no capture folder at '{tried[0]}' nor at '{tried[1]}' (where it was "
                         "relative to the .blend when saved): Import Capture, or set Capture")


def capture_folder(scene, report=None):
    """The capture folder (find_capture). When it was found through the .blend's place, the
    stored path becomes it and `report` (an operator's, else print) says so: once, since the
    stored path is found from then on. Main thread only (it writes the scene)."""
    folder, moved_from = find_capture(scene)
    if moved_from is not None:
        settings = scene.meshcap
        settings.capture_dir = settings.capture_recorded = folder
        message = (f"MeshCap: the capture folder is not at '{moved_from}' any more: using "
                   f"'{folder}', where it is relative to the .blend")
        if report is not None:
            report({"INFO"}, message)
        else:
            print(message)
    return folder


def capture_or_report(scene, operator):
    """capture_folder(), or None after reporting the error on `operator`."""
    try:
        return capture_folder(scene, operator.report)
    except CaptureMissing as error:
        operator.report({"ERROR"}, f"MeshCap: {error}")
        return None


def remember_capture(scene):
    """Records where the capture folder is, for find_capture after a move: the stored path made
    absolute, and the anchor Text's path (relative to the .blend once it is saved, which Blender
    then keeps up to date). A folder that is not there is not recorded: the anchor keeps the
    place it had, which is how a moved capture is found."""
    settings = scene.meshcap
    if not settings.capture_dir:
        return
    folder = _normal(settings.capture_dir)
    if not os.path.isdir(folder):
        return
    if settings.capture_dir != folder:
        settings.capture_dir = folder  # a "//" path would break on Save As elsewhere
    anchor = settings.capture_anchor
    if anchor is None or any(other.meshcap.capture_anchor == anchor
                             for other in bpy.data.scenes if other != scene):
        anchor = bpy.data.texts.new(ANCHOR_NAME)  # a scene copied with its settings gets its own
        anchor.write(ANCHOR_TEXT)
        settings.capture_anchor = anchor
    # Relative to where the .blend is now: Save As rebases relative paths only.
    path = bpy.path.relpath(folder) if bpy.data.filepath else folder
    if anchor.filepath != path:
        anchor.filepath = path
    settings.capture_recorded = folder


def cache_dir(scene, create=False):
    """The tracking cache: the Cache setting; else the temporary folder of a Track made before
    the .blend was first saved, while it has not been moved; else meshcap_cache next to the
    .blend. An unsaved .blend without one: a new temporary folder with `create` (recorded for
    the next Track and the first save), else None."""
    settings = scene.meshcap
    if settings.cache_dir:
        return bpy.path.abspath(settings.cache_dir)
    if settings.cache_pending and os.path.isdir(settings.cache_pending):
        return settings.cache_pending
    if bpy.data.filepath:
        return bpy.path.abspath("//" + CACHE_NAME)
    if not create:
        return None
    folder = tempfile.mkdtemp(prefix=f"meshcap_cache_{bpy.path.clean_name(scene.name)}_")
    settings.cache_pending = folder
    return folder


def _move_folder(source, target):
    """Moves `source` to the new `target`: renamed, or copied to a partial folder, renamed into
    place, and only then `source` removed. OSError leaves `source` as it was."""
    try:
        os.rename(source, target)
        return
    except OSError:
        pass  # another file system (or a locked file): copy
    partial = f"{target}.partial-{os.getpid()}"
    try:
        shutil.copytree(source, partial)
        os.rename(partial, target)
    except OSError:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    shutil.rmtree(source, ignore_errors=True)


def adopt_pending_caches(track_running=False):
    """Moves each scene's temporary cache next to the saved .blend (see the module). Returns the
    scenes whose cache moved."""
    moved = []
    if not bpy.data.filepath or track_running:
        return moved
    target = bpy.path.abspath("//" + CACHE_NAME)
    for scene in bpy.data.scenes:
        settings = scene.meshcap
        source = settings.cache_pending
        if not source or settings.cache_dir:
            continue
        if not os.path.isdir(source):
            settings.cache_pending = ""
            continue
        if os.path.isdir(target) and not os.listdir(target):
            os.rmdir(target)
        if os.path.exists(target):
            settings.status = (f"MeshCap: the tracking cache stays in '{source}': '{target}' "
                               "already exists")
            continue
        try:
            _move_folder(source, target)
        except OSError as error:
            settings.status = f"MeshCap: the tracking cache stays in '{source}': {error}"
            continue
        settings.cache_pending = ""
        moved.append(scene)
    return moved
