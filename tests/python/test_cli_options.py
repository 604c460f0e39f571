"""The CLI's deformation flags reach the same options as the Python keywords: a short run of the
sample with non-default --rigid-iterations, --twist-planarity, --preserve-volume,
--contour-track-weight and --contour-proxy is
reproduced by deform_tracks given the same keys on that run's tracks, and not by the defaults."""

import json
import os
import re
import subprocess

import numpy as np

from conftest import SAMPLE, SOURCE_DIR, run_cli, meshcap_cli
from meshcap import _core
from meshcap.core import pc2

FLAGS = {"--rigid-iterations": ("rigid_iterations", 1),
         "--twist-planarity": ("twist_planarity", 0.0),
         "--preserve-volume": ("preserve_volume", 0),
         "--contour-track-weight": ("contour_track_weight", 5.0),
         "--contour-proxy": ("contour_proxy_vertices", 1000)}


def test_deformation_flags_match_the_python_keys(tmp_path):
    cli = meshcap_cli()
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
    cli = meshcap_cli()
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


def _flags(command):
    return set(re.findall(r"^\s+(?:-\w,)?--([\w-]+)", run_cli(command, "--help").stdout, re.M))


def test_a_run_records_the_options_it_used(tmp_path):
    """run.json held no settings, so runs over several T_DIST could not be told apart."""
    out = tmp_path / "run"
    done = run_cli("run", SAMPLE, "-o", str(out), "--frames", "0:3", "-q", "--no-report",
                    "--t-dist", "0.12", "--guided", "0", "--flow-set", "fast_brox_warps=2")
    assert done.returncode == 0, done.stderr
    options = json.load(open(out / "run.json"))["options"]
    assert options["t-dist"] == 0.12
    assert options["guided"] is False and options["no-report"] is True
    assert options["frames"] == "0:3" and options["flow"] == "fast"
    assert options["flow-set"]["fast_brox_warps"] == 2
    assert options["t-match"] == 0.8 and options["contour-proxy"] == 1200  # the defaults
    # Named as the flags are (seed and flow-margin are Python keywords only).
    flags = _flags("run")
    assert set(options) - flags == {"seed", "flow-margin"}, set(options) - flags
    # Every setting of the run is there but the output and the progress.
    assert flags - set(options) == {"scan", "out", "quiet", "help"}, flags - set(options)


# A bad value of a flag is reported under that flag's name, not the C++ field's.
FLAG_ERRORS = [
    (["run", SAMPLE, "-o", "{tmp}", "--t-dist", "-1"], "--t-dist must be > 0 (metres)"),
    (["run", SAMPLE, "-o", "{tmp}", "--threads", "-1"], "--threads must be >= 0"),
    (["run", SAMPLE, "-o", "{tmp}", "--voxel", "0"], "--voxel must be positive"),
    (["run", SAMPLE, "-o", "{tmp}", "--t-match", "2"], "--t-match (T_MATCH) must be in (0, 1]"),
    (["run", SAMPLE, "-o", "{tmp}", "--max-features", "-1"],
     "--max-features must be >= 0 (0 = all)"),
    (["run", SAMPLE, "-o", "{tmp}", "--fit-weight", "0"], "--fit-weight must be > 0"),
    (["run", SAMPLE, "-o", "{tmp}", "--contour-track-weight", "0"],
     "--contour-track-weight must be > 0"),
    (["run", SAMPLE, "-o", "{tmp}", "--late-rounds", "0"], "--late-rounds must be in 1..10"),
    (["run", SAMPLE, "-o", "{tmp}", "--recover-band", "2"], "--recover-band must be in (0, 1]"),
    (["run", SAMPLE, "-o", "{tmp}", "--flow-set", "alpha=-1"],
     "--flow-set alpha must be > 0 (got -1)"),
    (["track", SAMPLE, "-o", "{tmp}", "--threads", "-1"], "--threads must be >= 0"),
    (["track", SAMPLE, "-o", "{tmp}", "--fb-error", "-1"], "--fb-error must be finite and >= 0"),
    (["flow", "a.png", "b.png", "-o", "{tmp}/f.flo", "--max-fb-error", "-1"],
     "--max-fb-error must be finite and >= 0"),
    (["flow", "a.png", "b.png", "-o", "{tmp}/f.flo", "--set", "alpha=-1"],
     "--set alpha must be > 0 (got -1)"),
    (["hull", SAMPLE, "-o", "{tmp}/h.ply", "--voxel", "0"], "--voxel must be positive"),
    (["hull", SAMPLE, "-o", "{tmp}/h.ply", "--footprint", "2"], "--footprint must be in [0, 1]"),
    (["silhouettes", SAMPLE, "-o", "{tmp}", "--chroma", "5"], "--chroma must be in (0, 2)"),
    (["calib", "convert", "in.toml", "{tmp}/c.json", "--fps", "0"], "--fps must be positive"),
]


def test_errors_name_the_flag_and_bad_commands_are_named(tmp_path):
    for arguments, message in FLAG_ERRORS:
        done = run_cli(*[a.replace("{tmp}", str(tmp_path)) for a in arguments])
        assert (done.returncode, done.stderr) == (2, f"meshcap: error: {message}\n"), arguments
    done = run_cli("run", SAMPLE, "-o", str(tmp_path), "--flow-set", "nosuch=1")
    assert done.returncode == 2
    assert ("--flow-set nosuch=1: FlowOptions has no numeric field 'nosuch' (the fields: alpha, "
            in done.stderr), done.stderr
    assert "fast_brox_warps" in done.stderr, done.stderr  # the valid names are listed
    # A 0/1 option takes 0 or 1 (CLI11 read 2 as on).
    for flag in ("--guided", "--flow-subject", "--patch-refine", "--select-over-time", "--fit",
                 "--contour", "--late-tracks", "--preserve-volume", "--cross-view"):
        done = run_cli("run", SAMPLE, "-o", str(tmp_path), flag, "2")
        assert done.returncode == 2 and "not in {0,1}" in done.stderr, (flag, done.stderr)
    done = run_cli("frobnicate")
    assert done.returncode == 2
    assert "unknown command 'frobnicate'; the commands: info, calib, " in done.stderr, done.stderr
    # Negated flags without CLI11's "{false}", and flow's defaults shown.
    assert "{false}" not in run_cli("run", "--help").stdout
    assert "{false}" not in run_cli("flow-eval", "--help").stdout
    flow = run_cli("flow", "--help").stdout
    for shown in ("{brox,fast}=fast", "--max-fb-error FLOAT=1 ", "--max-warp-error FLOAT=25 "):
        assert shown in flow, flow
