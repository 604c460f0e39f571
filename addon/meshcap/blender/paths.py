"""Where the capture folder and the tracking cache are once the .blend has moved.

The capture. Scene.meshcap.capture_dir holds the folder as an absolute path. Blender rebases the
file paths of its own data (images, texts, caches) when a .blend is saved elsewhere, not custom
string properties, and Blender 3.4's save handlers are not told where the file goes. So the
folder is also the file path of a hidden Text (".MeshCap Capture", Scene.meshcap.capture_anchor):
Blender makes that path relative on the first save (the default "Relative Paths" preference)
and rebases it on Save As ("Remap Relative"), as it does for the cameras' background images.
The folder of the .blend when that path was written (Scene.meshcap.capture_blend_dir) is kept
too. find_capture() uses capture_dir, unless the .blend has moved since (another folder than the
recorded one) and the Text's path, against where the .blend is now, is another folder that exists:
that is the project's own capture (a copied project, its original still there), which is then
used and stored. When capture_dir is gone, the Text's path is used as well. A Capture set since
the recording is the user's choice: it is not second-guessed.

The cache. Before the .blend is first saved, Track caches in a new temporary folder
(Scene.meshcap.cache_pending); on save it is moved to meshcap_cache next to the .blend, where
the cache of a saved .blend is, unless a Track is running (it moves when that Track ends) or
that folder already exists (then the temporary one stays in use: nothing is overwritten). A
temporary cache that no saved .blend names (the session was never saved) is removed when its data
goes: another file is loaded, File > New, the add-on is disabled or Blender quits.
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


def _blend_folder():
    return os.path.dirname(os.path.normpath(bpy.data.filepath)) if bpy.data.filepath else ""


def find_capture(scene):
    """(folder, moved_from): the capture folder, and the stored folder it replaces when it was
    found through its place relative to the .blend (else None): because the stored one is gone,
    or because the .blend has moved since it was recorded and the project has its own capture
    there (a copy; the stored one is the original's). Changes nothing; CaptureMissing names
    every folder tried."""
    settings = scene.meshcap
    if not settings.capture_dir:
        raise CaptureMissing("no capture folder is set (Import Capture)")
    stored = _normal(settings.capture_dir)
    relative = None
    anchor = settings.capture_anchor
    # Only for the folder it was recorded with: a Capture typed in since is not second-guessed.
    if (anchor is not None and anchor.filepath and settings.capture_recorded == settings.capture_dir
            and (bpy.data.filepath or not anchor.filepath.startswith("//"))):
        relative = _normal(anchor.filepath)
    if os.path.isdir(stored):
        # Blender keeps the Text's path on the stored folder on every save and Save As: it points
        # elsewhere only when the .blend was moved or copied without Blender.
        moved = (relative is not None and relative != stored and os.path.isdir(relative)
                 and _normal(settings.capture_blend_dir) != _blend_folder())
        return (relative, stored) if moved else (stored, None)
    tried = [stored]
    if relative is not None:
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
        settings.capture_blend_dir = _blend_folder()  # where the Text's path is relative to
        if os.path.isdir(moved_from):
            message = (f"MeshCap: the .blend has moved: using its own capture folder '{folder}', "
                       f"where it is relative to the .blend, instead of '{moved_from}' (set "
                       "Capture to use that one)")
        else:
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
    """Records where the capture folder is, for find_capture after a move: the folder the
    operators would use (capture_folder: a moved or copied project's own capture) as the stored
    path, made absolute, the anchor Text's path (relative to the .blend once it is saved, which
    Blender then keeps up to date) and the .blend's folder. When no folder is found, nothing is
    recorded: the anchor keeps the place it had, which is how a moved capture is found."""
    settings = scene.meshcap
    if not settings.capture_dir:
        return
    try:
        # The folder the operators would use: a copied project's own capture, not the
        # original's because that still exists (the Text would then leave the project).
        folder = capture_folder(scene)
    except CaptureMissing:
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
    # Where the .blend is now (Blender 3.4's save handlers are not told where a Save As puts it:
    # then Blender rebases the Text's path and this stays the folder saved from).
    settings.capture_blend_dir = _blend_folder()


# The temporary caches this Blender session made that no saved .blend names (cache_dir below).
_TEMPORARY = set()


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
    _TEMPORARY.add(folder)
    return folder


def keep_saved_caches():
    """After a save (a Save Copy too): the temporary caches still pending are named by a saved
    .blend now, so they are its cache and no longer the session's to remove."""
    for scene in bpy.data.scenes:
        _TEMPORARY.discard(scene.meshcap.cache_pending)


def remove_unsaved_caches(keep=None):
    """Removes the temporary caches of this session that no saved .blend names (see the module),
    but `keep` (the folder a Track still writes into). Before the session's data goes."""
    for folder in sorted(_TEMPORARY):
        if keep is not None and os.path.normpath(folder) == os.path.normpath(keep):
            continue
        shutil.rmtree(folder, ignore_errors=True)
        if not os.path.exists(folder):
            _TEMPORARY.discard(folder)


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
    """Moves each scene's temporary cache next to the saved .blend (see the module). Returns
    {scene name: why its cache stays} of the caches that could not move (also in its status)."""
    staying = {}
    if not bpy.data.filepath or track_running:
        return staying
    target = bpy.path.abspath("//" + CACHE_NAME)
    for scene in bpy.data.scenes:
        settings = scene.meshcap
        source = settings.cache_pending
        if not source or settings.cache_dir:
            continue
        if not os.path.isdir(source):
            settings.cache_pending = ""
            _TEMPORARY.discard(source)
            continue
        if os.path.isdir(target) and not os.listdir(target):
            os.rmdir(target)
        if os.path.exists(target):
            settings.status = staying[scene.name] = (
                f"MeshCap: the tracking cache stays in '{source}': '{target}' already exists")
            continue
        try:
            _move_folder(source, target)
        except OSError as error:
            settings.status = staying[scene.name] = (
                f"MeshCap: the tracking cache stays in '{source}': {error}")
            continue
        settings.cache_pending = ""
        _TEMPORARY.discard(source)
    return staying


def numbered(path, number):
    """`path` with `.NNN` before its extension (`//a.pc2`, 2 -> `//a.002.pc2`); 0 = itself."""
    if number == 0:
        return path
    stem, ext = os.path.splitext(path)
    return f"{stem}.{number:03d}{ext}"


def unnumbered(path):
    """`path` without numbered's `.NNN` (`//a.002.pc2` -> `//a.pc2`); itself when it has none."""
    stem, ext = os.path.splitext(path)
    base, dot, number = stem.rpartition(".")
    return f"{base}{ext}" if dot and len(number) == 3 and number.isdigit() else path


def first_free(setting, absolute):
    """The setting (a path as the user gave it, `//` or not) and file of the first of
    `absolute`, `<stem>.001<ext>`, ... not on disk: a file some undo step, another .blend or the
    user may still use is never overwritten."""
    number = 0
    while os.path.exists(numbered(absolute, number)):
        number += 1
    return numbered(setting, number), numbered(absolute, number)
