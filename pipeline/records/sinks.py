"""Where a Rerun stream goes: a file, a running viewer or gRPC server, or a spawned viewer.

A gRPC sink that cannot reach its server buffers without end, and a flush then waits forever;
so :func:`check_destination` makes sure a ``connect`` server answers before any work starts,
and every flush has a finite timeout.
"""

from __future__ import annotations

import os
import shutil
import socket
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import urlsplit

from ..errors import PipelineError

if TYPE_CHECKING:  # Rerun's import (about a second) only where a stream is opened: not for --rerun off
    import rerun as rr

DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
_SCHEMES = {"rerun+http": 80, "rerun+https": 443, "rerun": 443}  #: scheme -> default port
FLUSH_TIMEOUT = 60.0  #: seconds a close waits for a stream to drain
DISCONNECT_TIMEOUT = 15.0  #: seconds a close waits for the sinks to finish once drained (or given up)
CONNECT_TIMEOUT = 2.0  #: seconds to wait for a running server to accept a connection
SPAWN_TIMEOUT = 15.0  #: seconds to wait for a spawned viewer to start listening


def grpc_address(url: str) -> tuple[str, int]:
    """(host, port) of a Rerun gRPC URL ``rerun+http://HOST:PORT/proxy``; bad URLs raise."""
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError:  # a broken IPv6 bracket, a port that is no number
        raise PipelineError(f"--rerun-url '{url}' is not a Rerun gRPC URL like {DEFAULT_URL}") from None
    if parts.scheme not in _SCHEMES or not parts.hostname or parts.path != "/proxy" or port == -1:
        raise PipelineError(f"--rerun-url '{url}' is not a Rerun gRPC URL like {DEFAULT_URL}")
    return parts.hostname, port if port is not None else _SCHEMES[parts.scheme]


def wait_for_server(url: str, timeout: float) -> None:
    """Return once something accepts TCP connections at ``url``; raise after ``timeout`` s."""
    host, port = grpc_address(url)
    deadline = time.monotonic() + timeout
    while True:
        try:
            socket.create_connection((host, port), timeout=min(1.0, timeout)).close()
            return
        except OSError as exc:
            if time.monotonic() >= deadline:
                raise PipelineError(
                    f"no Rerun viewer or gRPC server answers at {url} ({exc.strerror or exc}); start one "
                    f"(`rerun --serve-grpc` or `rerun`) or choose --rerun save"
                ) from None
            time.sleep(0.1)


def viewer_executable() -> str | None:
    """The ``rerun`` executable a spawned viewer runs: the one on PATH, else the one beside this Python (the
    environment's, found without activating it); None where there is none."""
    beside = Path(sys.executable).parent / "rerun"
    return shutil.which("rerun") or (str(beside) if beside.is_file() else None)


def check_destination(mode: str, url: str | None) -> None:
    """Refuse a bad ``--rerun-url``; for ``connect`` a server that does not answer; for ``spawn`` a machine that
    cannot show a viewer (no ``rerun`` executable, or on Linux no display)."""
    if mode in ("connect", "spawn"):
        grpc_address(url or DEFAULT_URL)
    if mode == "connect":
        wait_for_server(url or DEFAULT_URL, CONNECT_TIMEOUT)
    if mode == "spawn":
        instead = (
            "use --rerun save and open the .rrd file where there is a display, --rerun connect to a viewer or "
            "`rerun --serve-grpc` elsewhere, or `python -m pipeline screenshot` (headless Chromium)"
        )
        if viewer_executable() is None:
            raise PipelineError(f"--rerun spawn starts Rerun's viewer, and no `rerun` executable is here; {instead}")
        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise PipelineError(
                f"--rerun spawn starts Rerun's viewer, and this machine has no display (DISPLAY and "
                f"WAYLAND_DISPLAY are unset); {instead}"
            )


def open_stream(app_id: str, recording_id: str, mode: str, url: str | None, *, rrd: Path | None) -> rr.RecordingStream:
    """A recording stream with the sinks of ``mode`` (``save``, ``connect`` or ``spawn``).

    ``connect`` streams to ``url`` (default :data:`DEFAULT_URL`; call :func:`check_destination`
    first), ``spawn`` starts a viewer on the port of ``url`` and streams to it; with ``rrd`` the
    stream is also written to that file.
    """
    import rerun as rr

    rec = rr.RecordingStream(app_id, recording_id=recording_id)
    sinks: list[rr.GrpcSink | rr.FileSink] = []
    if mode in ("connect", "spawn"):
        url = url or DEFAULT_URL
        if mode == "spawn":
            rr.spawn(port=grpc_address(url)[1], connect=False, executable_path=viewer_executable(), recording=rec)
            try:
                wait_for_server(url, SPAWN_TIMEOUT)
            except PipelineError:
                raise PipelineError(
                    f"the spawned Rerun viewer did not start listening at {url} within {SPAWN_TIMEOUT:g} s "
                    f"(is there a display? `rerun` on PATH?); use --rerun save and open the .rrd file "
                    f"elsewhere"
                ) from None
        sinks.append(rr.GrpcSink(url))
    elif mode != "save":
        raise PipelineError(f"--rerun must be save, connect or spawn (got '{mode}')")
    if rrd is not None:
        sinks.append(rr.FileSink(str(rrd)))
    rec.set_sinks(*sinks)
    return rec


def write_failure(path: Path | None) -> str | None:
    """Why writing ``path`` fails, when the file system can tell: its size reached the process's
    file-size limit, or the disk is full. None when neither explains it."""
    if path is None:
        return None
    import os
    import resource

    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    try:
        size = path.stat().st_size
        if limit != resource.RLIM_INFINITY and size >= limit - 65536:
            return f"cannot write {path}: File too large (the file-size limit is {limit} bytes)"
        fs = os.statvfs(path.parent)
        if fs.f_bavail * fs.f_frsize < 65536:
            return f"cannot write {path}: No space left on device"
    except OSError:
        return None
    return None


def flush_stream(rec: rr.RecordingStream, path: Path | None, timeout: float = FLUSH_TIMEOUT) -> None:
    """Drain the stream's sinks within ``timeout`` seconds; a sink that cannot (a full disk, a server
    gone) raises PipelineError. A file at its size limit, or on a full disk, is said at once (the
    SDK's file writer has stopped, and a flush would wait the whole timeout)."""
    failure = write_failure(path)
    if failure is not None:
        raise PipelineError(failure)
    try:
        rec.flush(timeout_sec=timeout)
    except RuntimeError as exc:
        raise PipelineError(write_failure(path) or f"the Rerun stream did not drain in {timeout:g} s: {exc}") from None


def close_stream(rec: rr.RecordingStream, timeout: float = FLUSH_TIMEOUT) -> None:
    """Drain and close every sink; a stream that cannot drain in ``timeout`` seconds raises (0: a
    stream known to be stuck is not waited for). Closing waits at most :data:`DISCONNECT_TIMEOUT`:
    it finishes the file sink's footer when a server went away, but the SDK's disconnect blocks on
    a file sink that failed, and the process then ends without it."""
    try:
        if timeout > 0:
            rec.flush(timeout_sec=timeout)
    except RuntimeError as exc:
        raise PipelineError(f"the Rerun stream did not drain in {timeout:g} s: {exc}") from None
    finally:
        closing = threading.Thread(target=rec.disconnect, daemon=True)
        closing.start()
        closing.join(DISCONNECT_TIMEOUT)
