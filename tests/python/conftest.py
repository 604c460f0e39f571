import os
import sys

SOURCE_DIR = os.environ.get("MESHCAP_SOURCE_DIR",
                            os.path.dirname(os.path.dirname(os.path.dirname(__file__))))
SAMPLE = os.path.join(SOURCE_DIR, "blend_samples", "cesium_walk")

# Run from a plain checkout too: the staged add-on (with meshcap._core) lives in build/addon.
_stage = os.path.join(os.environ.get("MESHCAP_BUILD_DIR", os.path.join(SOURCE_DIR, "build")),
                      "addon")
if _stage not in sys.path:
    sys.path.insert(0, _stage)


def meshcap_cli():
    """The built `meshcap` executable (MESHCAP_CLI, made absolute: some tests run it from
    another folder); the test is skipped without it."""
    import pytest
    cli = os.environ.get("MESHCAP_CLI")
    if not cli or not os.path.exists(cli):
        pytest.skip("the meshcap CLI is not built")
    return os.path.abspath(cli)


def run_cli(*arguments):
    """`meshcap ARGUMENTS`, its output captured as text."""
    import subprocess
    return subprocess.run([meshcap_cli(), *arguments], capture_output=True, text=True)


def file_size_limit(limit):
    """A full disk for the child: no file grows past `limit` bytes (writes fail with EFBIG)."""
    import resource
    import signal

    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
    return apply


def reaped_child():
    """The pid of a process that has ended."""
    import subprocess
    child = subprocess.Popen(["true"])
    child.wait()
    return child.pid


def start_until(arguments, pattern):
    """`meshcap ARGUMENTS` started, its stderr read until it matches the bytes regex `pattern`:
    the process and what it printed so far."""
    import re
    import subprocess
    process = subprocess.Popen([meshcap_cli(), *arguments], stderr=subprocess.PIPE,
                               stdout=subprocess.DEVNULL)
    seen = b""
    while not re.search(pattern, seen):
        chunk = process.stderr.read1(4096)
        assert chunk, seen.decode(errors="replace")
        seen += chunk
    return process, seen
