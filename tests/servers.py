"""Servers the tests start on loopback and stop by their own process ids."""

import contextlib
import os
import signal
import socket
import subprocess
import time
import warnings

from rerun.chunk import RrdReader

from pipeline.records.sinks import wait_for_server

from specs import RERUN


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class GrpcServer:
    """``rerun --serve-grpc`` on 127.0.0.1, saving everything it receives to ``received``."""

    def __init__(self, folder):
        self.port = free_port()
        self.url = f"rerun+http://127.0.0.1:{self.port}/proxy"
        self.received = folder / "received.rrd"
        self.log = open(folder / "server.log", "wb")  # noqa: SIM115 (closed in stop())
        self.proc = subprocess.Popen(
            [str(RERUN), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(self.port), "--save", str(self.received)],
            stdout=self.log,
            stderr=subprocess.STDOUT,
            env=dict(os.environ, RERUN_ANALYTICS="false"),
            process_group=0,  # `rerun` is a wrapper around the native server: both are stopped as a group
        )
        wait_for_server(self.url, 30.0)

    def stop(self) -> None:
        """Ctrl-C the server's process group (it finishes the saved stream), then collect what it received;
        whatever of the group is still there after 30 s is killed."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGINT)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(30)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait()
        self.log.close()

    def settle(self, quiet: float = 2.0, deadline: float = 60.0) -> None:
        """Wait until the saved stream has stopped growing for ``quiet`` seconds: a client's flush
        returns once its data is on the wire, and the server writes it to ``--save`` a moment later
        (stopping it at once can lose the last chunks it had not written yet)."""
        end = time.monotonic() + deadline
        size, since = -1, time.monotonic()
        while time.monotonic() < end:
            now = self.received.stat().st_size if self.received.exists() else 0
            if now != size:
                size, since = now, time.monotonic()
            elif time.monotonic() - since >= quiet:
                return
            time.sleep(0.1)

    def received_summary(self) -> str:
        self.settle()
        self.stop()
        with warnings.catch_warnings():  # a received stream has no footer: read it whole
            warnings.filterwarnings("ignore", "RRD file has no footer")
            return str(RrdReader(self.received).stream().collect().summary())
