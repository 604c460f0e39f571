"""The CLI's deformation flags reach the same options as the Python keywords: a short run of the
sample with non-default --rigid-iterations, --twist-planarity, --preserve-volume,
--contour-track-weight and --contour-proxy is
reproduced by deform_tracks given the same keys on that run's tracks, and not by the defaults."""

import json
import os
import re
import subprocess

import numpy as np
import pytest

from conftest import SAMPLE, SOURCE_DIR
from meshcap import _core
from meshcap.core import pc2

FLAGS = {"--rigid-iterations": ("rigid_iterations", 1),
         "--twist-planarity": ("twist_planarity", 0.0),
         "--preserve-volume": ("preserve_volume", 0),
         "--contour-track-weight": ("contour_track_weight", 5.0),
         "--contour-proxy": ("contour_proxy_vertices", 1000)}


def test_deformation_flags_match_the_python_keys(tmp_path):
    cli = os.environ.get("MESHCAP_CLI")
    if not cli or not os.path.exists(cli):
        pytest.skip("the meshcap CLI is not built")
    out = tmp_path / "run"
    command = [cli, "run", SAMPLE, "-o", str(out), "--frames", "0:6", "-q", "--no-report"]
    for flag, (_, value) in FLAGS.items():
        command += [flag, str(value)]
    subprocess.run(command, check=True)

    mesh = _core.read_mesh(os.path.join(SAMPLE, "scan.obj"))
    alignment = json.load(open(out / "run.json"))["alignment"]
    V = mesh["V"].astype(np.float32).astype(np.float64)  # as the CLI rounds the scan
    V = V @ np.array(alignment["R"]).T + np.array(alignment["t"])
    tracks = np.load(out / "tracks.npz")

    def deform(**keys):
        return _core.deform_tracks(V, mesh["F"], tracks["positions"], tracks["confidence"],
                                   tracks["frames"], capture=SAMPLE, **keys)["vertices"]

    anim = pc2.read(out / "anim.pc2")[0]
    same = deform(**{key: value for key, value in FLAGS.values()})
    assert anim.shape == same.shape == (6, len(V), 3)
    assert np.abs(same - anim).max() < 1e-5
    # Each flag changes the result on its own: the CLI did not ignore any of them.
    for flag, (key, _) in FLAGS.items():
        others = {k: v for k, v in FLAGS.values() if k != key}
        moved = np.linalg.norm(deform(**others) - anim, axis=2).max()
        assert moved > 1e-3, f"{flag}: the defaults' result is within {moved:.2e} m of the run"


COMMANDS = ("info", "calib convert", "silhouettes", "hull", "flow", "flow-eval", "track", "run",
            "eval", "report")


def test_the_readme_documents_every_flag_of_every_command():
    """The README is the manual: each option a command's --help lists appears in it (long or
    short form), so a new flag cannot ship undocumented."""
    cli = os.environ.get("MESHCAP_CLI")
    if not cli or not os.path.exists(cli):
        pytest.skip("the meshcap CLI is not built")
    readme = open(os.path.join(SOURCE_DIR, "README.md")).read()
    missing, seen = [], 0
    for command in COMMANDS:
        done = subprocess.run([cli, *command.split(), "--help"], capture_output=True, text=True)
        assert done.returncode == 0, (command, done.stderr)
        for line in done.stdout.splitlines():
            m = re.match(r"\s+((?:-\w,)?--[\w-]+)", line)
            if not m or "--help" in m.group(1):
                continue
            seen += 1
            forms = m.group(1).split(",")
            if not any(re.search(re.escape(f) + r"(?![\w-])", readme) for f in forms):
                missing.append(f"{command} {m.group(1)}")
    assert seen > 100, seen  # the help was parsed
    assert not missing, missing
