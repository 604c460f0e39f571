"""Long work off Blender's main thread.

A Job runs `work(progress)` in a worker thread. The native core calls `progress(stage, camera,
frame, fraction)` from its threads; the call records the state and answers False once cancel()
was asked, which makes the core raise meshcap._core.CancelledError. The main thread polls
`snapshot()` from a timer (the modal operator) and is the only one to touch bpy data.
"""

import threading
import time


class Job:
    RUNNING, DONE, FAILED, CANCELLED = "RUNNING", "DONE", "FAILED", "CANCELLED"

    def __init__(self, work, name="MeshCap"):
        self.name = name
        self._work = work
        self._lock = threading.Lock()
        self._cancel = threading.Event()
        self._thread = None
        self._state = self.RUNNING
        self._stage, self._camera, self._frame, self._fraction = "starting", "", -1, 0.0
        self.result = None
        self.error = None
        self.started = None
        self.finished = None

    def start(self):
        self.started = time.monotonic()
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()
        return self

    def progress(self, stage, camera="", frame=-1, fraction=0.0):
        """The callback handed to the native core; returns False to cancel. Also takes the
        core's single dict(stage, camera, frame, fraction) argument."""
        if isinstance(stage, dict):
            stage, camera, frame, fraction = (stage.get("stage", ""), stage.get("camera", ""),
                                              stage.get("frame", -1), stage.get("fraction", 0.0))
        with self._lock:
            self._stage, self._camera, self._frame = stage, camera, frame
            self._fraction = min(max(float(fraction), 0.0), 1.0)
        return not self._cancel.is_set()

    def cancel(self):
        self._cancel.set()

    def join(self, timeout=None):
        if self._thread is not None:
            self._thread.join(timeout)
        return self.state

    @property
    def state(self):
        with self._lock:
            return self._state

    def snapshot(self):
        """(state, stage, camera, frame, fraction) as one consistent tuple."""
        with self._lock:
            return self._state, self._stage, self._camera, self._frame, self._fraction

    def _run(self):
        try:
            result = self._work(self.progress)
            state, error = self.DONE, None
        except Exception as exc:  # the main thread reports it; nothing may escape the thread
            result, error = None, exc
            state = self.CANCELLED if self._cancel.is_set() or _is_cancel(exc) else self.FAILED
        with self._lock:
            self.result, self.error, self._state = result, error, state
            self.finished = time.monotonic()


def _is_cancel(exc):
    return type(exc).__name__ in ("CancelledError", "Cancelled")


def describe(stage, camera, frame, fraction):
    """Status-bar text for a progress snapshot."""
    parts = [stage]
    if camera:
        parts.append(f"camera {camera}")
    if frame >= 0:
        parts.append(f"frame {frame}")
    return f"MeshCap: {' · '.join(parts)} ({100.0 * fraction:.0f}%)"
