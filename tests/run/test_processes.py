"""No process outlives its run, whatever ends it: signals during start-up, file-size limits, the end.

Every process a run starts inherits its environment, so a marker placed there finds them all, wherever
they were re-parented to."""

import json
import os
import resource
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from specs import ROOT, SHORT, write_spec

pytestmark = pytest.mark.slow


def marked(marker: str) -> list[int]:
    """The processes whose environment holds ``marker``."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if marker.encode() in (entry / "environ").read_bytes():
                    pids.append(int(entry.name))
            except OSError:
                continue
    return pids


def none_left(marker: str, grace: float = 5.0) -> list[int]:
    """The marked processes still alive after ``grace`` seconds (zombies are reaped by their parents)."""
    deadline = time.monotonic() + grace
    while (alive := marked(marker)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive


def start(tmp_path, name, *extra, preexec_fn=None, text=SHORT):
    marker = f"PIPELINE_TEST_RUN={uuid.uuid4().hex}"
    env = dict(os.environ, RERUN_ANALYTICS="false", MPLBACKEND="Agg", PIPELINE_TEST_RUN=marker.split("=")[1])
    spec = write_spec(tmp_path, text, f"{name}.toml")
    out = tmp_path / name
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "pipeline", "run", str(spec), "--out", str(out), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=preexec_fn,
    )
    return proc, out, marker


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
@pytest.mark.parametrize("when", ["imports", "run directory"])
def test_a_signal_during_start_up_leaves_no_lie_and_no_process(tmp_path, sig, when):
    proc, out, marker = start(tmp_path, "early")
    if when == "imports":
        time.sleep(0.5)  # the figure worker is starting, the run's own modules are being imported
    else:
        assert proc.stdout.readline().startswith("run ")  # the run directory exists now
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err
    if out.exists():  # then it says how the run ended
        res = json.loads((out / "results.json").read_text())
        assert res["status"] == "interrupted" and signal.Signals(sig).name in res["error"]
        assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    assert none_left(marker) == []


def test_a_file_size_limit_that_holds_no_records_is_refused_before_any_work(tmp_path):
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (1024, 1024))  # `ulimit -f 1`

    proc, out, marker = start(tmp_path, "tiny", "--rerun", "save", preexec_fn=limit)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "file-size limit is 1024 bytes" in err and "Traceback" not in err, err
    assert not out.exists()
    assert none_left(marker) == []


@pytest.mark.parametrize("rerun", ["off", "save"])
def test_a_file_size_limit_reached_mid_run_fails_it_naming_the_file(tmp_path, rerun):
    long = SHORT.replace("cycles = 2\nsamples_per_cycle = 20\ncircle", "cycles = 60\nsamples_per_cycle = 20\ncircle")

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))

    proc, out, marker = start(tmp_path, "full", "--rerun", rerun, preexec_fn=limit, text=long)
    _, err = proc.communicate(timeout=300)  # a run that kept writing into the limit would not end
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed" and "File too large" in res["error"]
    assert "run.mcap" in res["error"] or "run.rrd" in res["error"]
    assert none_left(marker) == []


def test_a_finished_run_leaves_no_process(tmp_path):
    proc, out, marker = start(tmp_path, "done", "--rerun", "save")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert json.loads((out / "results.json").read_text())["status"] == "complete"
    assert none_left(marker) == []


def test_a_disk_without_room_for_any_records_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    """A nearly full disk (here: statvfs says 200 KiB free, like a small tmpfs) is bad input, said before any work."""
    from types import SimpleNamespace

    from pipeline.cli import main

    real = os.statvfs

    def nearly_full(path):
        fs = real(path)
        return SimpleNamespace(f_bavail=200 * 1024 // fs.f_frsize, f_frsize=fs.f_frsize, f_blocks=fs.f_blocks)

    monkeypatch.setattr(os, "statvfs", nearly_full)
    out = tmp_path / "run"
    assert main(["run", str(write_spec(tmp_path)), "--out", str(out), "--rerun", "off"]) == 2
    err = capsys.readouterr().err
    assert "200 KiB free" in err and "Traceback" not in err and not out.exists()


def test_ctrl_c_while_the_modules_are_imported_ends_the_process_without_a_traceback():
    """SIGINT delivered exactly while ``python -m pipeline`` imports its command line: exit 130, one line."""
    script = (
        "import builtins, os, runpy, signal, sys\n"
        "real = builtins.__import__\n"
        "def importing(name, *args, **kwargs):\n"
        "    if name == 'cli':\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "    return real(name, *args, **kwargs)\n"
        "builtins.__import__ = importing\n"
        "sys.argv = ['pipeline', 'keys']\n"
        "runpy.run_module('pipeline', run_name='__main__', alter_sys=True)\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 130 and "Traceback" not in proc.stderr, proc.stderr
    assert "interrupted by SIGINT while starting: nothing ran" in proc.stderr


def test_a_signal_inside_a_compiled_modules_import_is_an_interruption_not_a_traceback(capsys, monkeypatch, tmp_path):
    """Ctrl-C while a compiled module initialises surfaces as ImportError("initialization failed") from the
    KeyboardInterrupt: the command ends interrupted (exit 130, one line), as for any other Ctrl-C."""
    import builtins

    from pipeline.cli import main

    real = builtins.__import__

    def importing(name, *args, **kwargs):
        if name.endswith("sweep.engine"):
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as exc:
                raise ImportError("initialization failed") from exc
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", importing)
    assert main(["sweep", str(write_spec(tmp_path, SHORT))]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "interrupted" and "Traceback" not in err
