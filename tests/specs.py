"""A short version of the paper spec for runs in tests, and the rerun CLI of this environment."""

import subprocess
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

ROOT = Path(__file__).resolve().parent.parent
RERUN = Path(sys.executable).parent / "rerun"
SHORT = """
[experiment]
name = "paper_short"
[robot]
urdf = "{urdf}"
end_effector = "end_effector"
[start]
theta = [1.75, -0.15]
[loop]
a = 0.4
b = 0.25
phi = 0.2
[maps]
grid = 24
[simulation]
cycles = 2
samples_per_cycle = 20
[tracking]
cycles = 2
samples_per_cycle = 20
circle_center = [0.0, -0.05]
[reference]
zeta_initial = 1.621e-3
a = 0.49696
b = 0.20122
phi = -0.04531
"""


def write_spec(folder: Path, text: str = SHORT, name: str = "spec.toml") -> Path:
    path = folder / name
    path.write_text(text.format(urdf=ROOT / "robots" / "paper_2link.urdf"))
    return path


def read_mcap(path):
    """(message counts, schema names, (decoded messages, channel metadata)) by topic."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        schemas = {
            summary.channels[cid].topic: summary.schemas[summary.channels[cid].schema_id].name
            for cid in summary.channels
        }
        metadata = {summary.channels[cid].topic: summary.channels[cid].metadata for cid in summary.channels}
        messages = {}
        for _, channel, _, msg in reader.iter_decoded_messages():
            messages.setdefault(channel.topic, []).append(msg)
    return counts, schemas, (messages, metadata)


def rrd_verify(path: Path) -> subprocess.CompletedProcess:
    """``rerun rrd verify`` on a file (no viewer, no analytics)."""
    return subprocess.run(
        [str(RERUN), "rrd", "verify", str(path)],
        capture_output=True,
        text=True,
        env={"RERUN_ANALYTICS": "false", "PATH": ""},
        timeout=120,
    )


#: a small sweep of the paper arm: 4 × 5 starts, the scan-only search (some starts have no loop)
SWEEP = (
    SHORT.replace("[maps]", '[search]\ntrace = "scan"\ncompare = false\nmax_iterations = 12\n[maps]')
    + """
[sweep]
stages = ["search"]
[[sweep.vary]]
key = "start.theta"
range = [[-3.141592653589793, 3.141592653589793, 4], [-1.0, 1.0, 5]]
endpoint = false
"""
)


def replay_matches(run: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    """``replay`` of a copy of ``run``, and ``rerun rrd compare`` of its replay.rrd with its run.rrd, both
    compacted the same way first (the SDK's batching splits live-logged rows at random)."""
    import shutil

    from pipeline.cli import main

    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    assert main(["replay", str(copy), "--rerun", "save"]) == 0
    compacted = []
    for name in ("run.rrd", "replay.rrd"):
        out = tmp_path / f"compact-{name}"
        proc = subprocess.run([RERUN, "rrd", "optimize", copy / name, "-o", out], capture_output=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        compacted.append(out)
    return subprocess.run(
        [RERUN, "rrd", "compare", "--unordered", *compacted], capture_output=True, text=True, timeout=120
    )
