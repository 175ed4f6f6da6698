"""`screenshot`'s refusals, before any server or browser starts: a browser path that is not there, and a sweep
directory's recording found as sweep.rrd (the browser check itself is tests/records/test_browser.py)."""

from pipeline.cli import main
from pipeline.run import screenshot as screenshot_module


def test_a_chromium_that_is_not_there_is_refused(tmp_path, capsys):
    (tmp_path / "run.rrd").write_bytes(b"")
    assert main(["screenshot", str(tmp_path), "--chromium", str(tmp_path / "no-such-browser")]) == 2
    assert "no such browser executable" in capsys.readouterr().err


def test_a_sweep_directory_shows_its_sweep_rrd(tmp_path, capsys, monkeypatch):
    (tmp_path / "sweep.rrd").write_bytes(b"")
    monkeypatch.setattr(screenshot_module, "find_chromium", lambda: None)
    assert main(["screenshot", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "no such recording" not in err and "no Chromium found" in err  # past the recording, to the browser


def test_sigterm_stops_the_server_and_the_browser(tmp_path):
    """SIGTERM to `screenshot` while its browser starts: the command ends with 128 + 15 and neither its Rerun
    server nor its browser (a stand-in that records its pid and waits) outlives it."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import rerun as rr

    (tmp_path / "figures").mkdir()  # as a run directory has
    rec = rr.RecordingStream("screenshot-test")
    rec.save(str(tmp_path / "run.rrd"))
    rec.log("points", rr.Points3D([[0.0, 0.0, 0.0]]))
    rec.flush()
    rec.disconnect()
    browser = tmp_path / "chromium"
    browser.write_text(f"#!/bin/sh\necho $$ > {tmp_path}/browser.pid\nexec sleep 120\n")
    browser.chmod(0o755)
    proc = subprocess.Popen(
        [sys.executable, "-m", "pipeline", "screenshot", str(tmp_path), "--chromium", str(browser)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 90
        while not (tmp_path / "browser.pid").exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert (tmp_path / "browser.pid").exists(), proc.stderr.read() if proc.poll() is not None else "no browser"
        children = _children(proc.pid)
        assert len(children) >= 2  # the server and the browser
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    finally:
        if proc.poll() is None:
            proc.kill()
    time.sleep(0.5)
    alive = [pid for pid in children if os.path.exists(f"/proc/{pid}") and not _zombie(pid)]
    assert not alive


def _children(pid):
    """The pids whose parent is ``pid`` (from /proc)."""
    import os

    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry))
    return out


def _zombie(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return False
