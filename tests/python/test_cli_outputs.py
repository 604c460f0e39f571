"""`meshcap run` / `track` / `eval` and their output folder: a folder that cannot be used is bad
input (status 2) named before any work; a full disk (a file size limit here) or Ctrl-C leaves the
previous outputs as they were, SIGTERM and SIGHUP too, and the first says at once that it is
cancelling; what a killed run left (a second Ctrl-C, kill -9) is removed by the next one; a
file that was not written is not claimed, and a previous eval.json does not outlive the run it
described; eval names a folder that is not a run and a run.json that is not JSON."""

import json
import os
import signal
import subprocess
import time

import pytest

from conftest import SAMPLE, file_size_limit, meshcap_cli, reaped_child, start_until

OUTPUTS = ["anim.pc2", "metrics.json", "report.html", "run.json", "tracks.npz"]
QUICK = ["--frames", "0:3", "--quiet"]


def _previous_run(out):
    """OUT with a previous run's outputs (markers) in it."""
    out.mkdir(parents=True, exist_ok=True)
    for name in OUTPUTS:
        (out / name).write_text("previous " + name)


def _assert_previous_run(out):
    assert sorted(os.listdir(out)) == OUTPUTS  # no temporary or stage folder left behind
    for name in OUTPUTS:
        assert (out / name).read_text() == "previous " + name, name


def test_an_unusable_output_or_cache_folder_is_bad_input_named_before_any_work(tmp_path):
    cli = meshcap_cli()
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    cases = [
        (["run", SAMPLE, "-o", str(a_file)], f"output folder '{a_file}' exists and is not a folder"),
        (["run", SAMPLE, "-o", ""], "output folder is an empty path"),
        (["run", SAMPLE, "-o", str(a_file / "sub")], f"output folder '{a_file / 'sub'}' cannot be created"),
        (["run", SAMPLE, "-o", str(tmp_path / "out"), "--cache", str(a_file)],
         f"cache folder '{a_file}' exists and is not a folder"),
        (["track", SAMPLE, "-o", str(a_file)], f"output folder '{a_file}' exists and is not a folder"),
    ]
    for arguments, message in cases:
        done = subprocess.run([cli, *arguments, *QUICK], capture_output=True, text=True)
        assert done.returncode == 2, (arguments, done.returncode, done.stderr)
        assert message in done.stderr, (arguments, done.stderr)
        assert "filesystem error" not in done.stderr
    # A folder the disk has no room for: found by the probe file, before any tracking.
    started = time.monotonic()
    done = subprocess.run([cli, "run", SAMPLE, "-o", str(tmp_path / "full"), "--frames", "0:3"],
                          capture_output=True, text=True, preexec_fn=file_size_limit(0))
    assert done.returncode == 2, done.stderr
    assert f"output folder '{tmp_path / 'full'}' cannot be written" in done.stderr
    assert "track forward" not in done.stderr and "hull" not in done.stderr, done.stderr
    assert time.monotonic() - started < 10
    assert os.listdir(tmp_path / "full") == []


def test_a_full_disk_during_the_run_keeps_the_previous_outputs(tmp_path):
    cli = meshcap_cli()
    out = tmp_path / "out"
    _previous_run(out)
    # Room for tracks.npz (12 KiB) but not for anim.pc2 (3 frames x 3273 vertices: 118 KiB).
    done = subprocess.run([cli, "run", SAMPLE, "-o", str(out), *QUICK], capture_output=True,
                          text=True, preexec_fn=file_size_limit(100_000))
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert f"error: {out / 'anim.pc2'}: writing failed" in done.stderr, done.stderr
    _assert_previous_run(out)


def test_a_report_that_cannot_be_written_is_not_claimed(tmp_path):
    cli = meshcap_cli()
    out = tmp_path / "out"
    _previous_run(out)
    # Room for every output but report.html (about 400 KiB for 3 frames).
    done = subprocess.run([cli, "run", SAMPLE, "-o", str(out), *QUICK], capture_output=True,
                          text=True, preexec_fn=file_size_limit(300_000))
    assert done.returncode == 0, done.stderr
    assert f"wrote {out}/{{tracks.npz,anim.pc2,metrics.json,run.json}}\n" in done.stdout
    assert "warning: report.html not written" in done.stderr, done.stderr
    # The previous run's page would describe other outputs than the new ones beside it.
    assert sorted(os.listdir(out)) == ["anim.pc2", "metrics.json", "run.json", "tracks.npz"]
    warnings = json.loads((out / "run.json").read_text())["warnings"]
    assert any(w.startswith("report.html not written") for w in warnings), warnings
    assert json.loads((out / "metrics.json").read_text())["features"] > 0


def _run_until(out, pattern):
    """`meshcap run` of the sample's first 3 frames into OUT, read until its progress on stderr
    matches `pattern`."""
    return start_until(["run", SAMPLE, "-o", str(out), "--frames", "0:3"], pattern)


def test_ctrl_c_during_the_deformation_keeps_the_previous_outputs(tmp_path):
    cli = meshcap_cli()
    out = tmp_path / "out"
    _previous_run(out)
    process, seen = _run_until(out, rb"deform")
    process.send_signal(signal.SIGINT)
    seen += process.stderr.read()
    assert process.wait(timeout=60) == 130, seen.decode(errors="replace")
    assert seen.count(b"meshcap: cancelling (Ctrl-C again to stop at once)\n") == 1, seen
    assert seen.index(b"meshcap: cancelling") < seen.index(b"meshcap: cancelled\n")
    # On a line of its own, and no status line drawn after it.
    before, after = seen.split(b"meshcap: cancelling")
    assert before.endswith(b"\n") and b"\r" not in after, seen
    _assert_previous_run(out)


@pytest.mark.parametrize("signum, status", [(signal.SIGTERM, 143), (signal.SIGHUP, 129),
                                            (signal.SIGINT, 130)])
def test_sigterm_and_sighup_cancel_as_ctrl_c_does_and_quiet_still_says_so(tmp_path, signum,
                                                                          status):
    cli = meshcap_cli()
    out = tmp_path / "out"
    _previous_run(out)
    process = subprocess.Popen([cli, "run", SAMPLE, "-o", str(out), *QUICK],
                               stderr=subprocess.PIPE, stdout=subprocess.DEVNULL)
    time.sleep(1.5)  # in the alignment (2.3 s), whose progress reports come 1.6 s apart
    process.send_signal(signum)
    seen = process.stderr.read().decode(errors="replace")
    assert process.wait(timeout=60) == status, seen
    name = {signal.SIGINT: "Ctrl-C", signal.SIGTERM: "SIGTERM", signal.SIGHUP: "SIGHUP"}[signum]
    # --quiet silences the progress, not the answer to the signal.
    assert seen == f"meshcap: cancelling ({name} again to stop at once)\nmeshcap: cancelled\n"
    _assert_previous_run(out)


def test_what_a_killed_run_left_is_removed_and_a_previous_eval_json_with_its_run(tmp_path):
    cli = meshcap_cli()
    out = tmp_path / "out"
    _previous_run(out)
    (out / "eval.json").write_text("previous eval.json")  # a `meshcap eval` of the previous run
    # As a run killed by a second Ctrl-C or kill -9 leaves them.
    dead = reaped_child()
    stage = out / f".meshcap_partial.{dead}.1"
    stage.mkdir()
    (stage / f".anim.pc2.{dead}.2.tmp").write_bytes(b"x" * 200_000)
    (out / f".report.html.{dead}.3.tmp").write_text("half")
    done = subprocess.run([cli, "run", SAMPLE, "-o", str(out), *QUICK], capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    assert (f"meshcap: removed {stage} (195.3 KiB), left by meshcap process {dead}, which no "
            "longer runs\n") in done.stderr, done.stderr
    assert f"meshcap: removed {out / f'.report.html.{dead}.3.tmp'} (" in done.stderr
    assert sorted(os.listdir(out)) == OUTPUTS  # eval.json described the previous outputs
    assert json.loads((out / "metrics.json").read_text())["features"] > 0


def test_a_second_ctrl_c_stops_at_once_and_the_next_command_cleans_up(tmp_path):
    cli = meshcap_cli()
    out = tmp_path / "out"
    _previous_run(out)
    # The alignment follows the hull with no progress report for about 2 s: the first Ctrl-C
    # waits for one, the second ends the program then, its stage folder left in OUT.
    process, seen = _run_until(out, rb"hull +100%")
    process.send_signal(signal.SIGINT)
    time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    seen += process.stderr.read()
    assert process.wait(timeout=60) == -signal.SIGINT, seen.decode(errors="replace")
    assert b"meshcap: cancelling (Ctrl-C again to stop at once)" in seen
    left = [name for name in os.listdir(out) if name not in OUTPUTS]
    assert left and all(name.startswith(".meshcap_partial.") for name in left), left
    for name in OUTPUTS:
        assert (out / name).read_text() == "previous " + name, name
    done = subprocess.run([cli, "track", SAMPLE, "-o", str(out), *QUICK], capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    for name in left:
        assert f"meshcap: removed {out / name} (" in done.stderr, (left, done.stderr)
    assert sorted(os.listdir(out)) == OUTPUTS


def test_eval_names_a_folder_that_is_not_a_run_and_a_malformed_run_json(tmp_path):
    cli = meshcap_cli()
    truth = os.path.join(SAMPLE, "ground_truth")
    empty = tmp_path / "empty"
    empty.mkdir()
    done = subprocess.run([cli, "eval", str(empty), "--ground-truth", truth], capture_output=True,
                          text=True)
    assert done.returncode == 2
    assert (f"error: {empty}: not the output folder of `meshcap run` (it has no run.json, "
            "anim.pc2 or tracks.npz)") in done.stderr, done.stderr
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "anim.pc2").write_bytes(b"")
    (broken / "run.json").write_text('{"scan": ')
    for command in (["eval", str(broken), "--ground-truth", truth], ["report", str(broken)]):
        done = subprocess.run([cli, *command], capture_output=True, text=True)
        assert done.returncode == 2, (command, done.stderr)
        assert f"error: {broken / 'run.json'}: not valid JSON" in done.stderr, done.stderr
