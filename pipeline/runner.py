"""Run an experiment spec end to end: a new run directory, the stages, every record.

Run directory (never reused): ``logs/<experiment>/<UTC time>-<short id>/`` or ``--out DIR``
(which must not exist or be empty) with ``spec.toml`` (the spec as run), ``manifest.json``,
``results.json`` (status ``running`` until the end, then ``complete`` or ``failed``),
``run.mcap``, ``run.rrd``, ``figures/*.png`` and ``report.md``.
"""

from __future__ import annotations

import datetime as dt
import json
import platform
import shutil
import subprocess
import sys
import uuid
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np

from .errors import PipelineError
from .experiment import ExperimentResult, build, run_stages
from .records.figures import write_figures
from .records.mcap_recorder import McapRecorder
from .records.report import write_report
from .records.rerun_recorder import RerunRecorder
from .records.rerun_sinks import check_destination
from .records.results import results_dict, write_results
from .spec import Spec

RERUN_MODES = ("save", "spawn", "connect", "off")
_PACKAGES = ("pin", "numpy", "scipy", "rerun-sdk", "mcap", "foxglove-sdk", "protobuf", "matplotlib")
_GAP = 1.0  #: seconds between stages on the recorded timeline
_RING = np.linspace(0.0, 1.0, 200)  #: loop parameters at which recorded loops are drawn


@dataclass
class RunOutcome:
    run_dir: Path
    status: str
    error: str | None
    result: ExperimentResult | None
    results: dict


def new_run_dir(spec: Spec, out: Path | None, logs: Path = Path("logs")) -> tuple[Path, str]:
    """Create the run directory; refuse an existing non-empty ``out``. Returns (dir, run id)."""
    run_id = uuid.uuid4().hex[:8]
    if out is not None:
        out = Path(out)
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise PipelineError(f"--out {out} exists and is not an empty directory; refusing to touch it")
        out.mkdir(parents=True, exist_ok=True)
        return out, run_id
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    run_dir = logs / spec.name / f"{stamp}-{run_id}"
    run_dir.mkdir(parents=True, exist_ok=False)
    return run_dir, run_id


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def _manifest(spec: Spec, run_id: str, started: str) -> dict:
    versions = {}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "run_id": run_id, "experiment": spec.name, "spec": str(spec.path), "urdf": str(spec.urdf),
        "python": sys.version.split()[0], "platform": platform.platform(), "machine": platform.machine(),
        "packages": versions, "git_commit": _git_commit(), "argv": sys.argv, "started": started,
    }


def _now() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")


class _Recording:
    """Feeds each finished stage to the recorders, laying stages end to end on one timeline."""

    def __init__(self, recorders):
        self.recorders = recorders
        self.clock = 0.0
        self.done: set[str] = set()

    def _each(self, method, *args, **kw):
        for r in self.recorders:
            getattr(r, method)(*args, **kw)

    def __call__(self, stage: str, res: ExperimentResult) -> None:
        if stage == "maps" and res.maps is not None:
            loops = {"initial": res.initial_loop.plane_points(_RING)}
            self._each("record_maps", res.maps, loops, self.clock)
            self.clock += _GAP
        elif stage == "loop search" and res.search is not None:
            loops = {"converged": res.search.loop.plane_points(_RING)}
            if res.reference is not None:
                loops["note_ellipse_II"] = res.reference.loop.plane_points(_RING)
            for r in (res.search, res.alternative_search):
                if r is not None:
                    self._each("record_search", r, self.clock)
                    self.clock += 0.01 * len(r.iterates.zeta) + _GAP
            self._each("record_maps", res.maps, loops, self.clock)
        elif stage == "cycle simulation":
            for name, sim in res.simulation.items():
                self._each("record_trajectory", f"simulation/{name}", sim.trajectory, self.clock)
                self.clock += float(sim.trajectory.t[-1]) + _GAP
        elif stage == "workspace tracking":
            for name, trk in (("C_W", res.tracking), ("circle", res.contrast)):
                if trk is not None and len(trk.trajectory.t) > 1:
                    self._each("record_trajectory", f"tracking/{name}", trk.trajectory, self.clock,
                               reference=trk.reference, error=trk.tracking_error)
                    self.clock += float(trk.trajectory.t[-1]) + _GAP


def run_spec(spec: Spec, out: Path | None = None, rerun: str = "save", rerun_url: str | None = None,
             progress=print, logs: Path = Path("logs")) -> RunOutcome:
    """Run every stage of ``spec`` and record it. Never raises for a failed stage: see ``status``."""
    if rerun not in RERUN_MODES:
        raise PipelineError(f"--rerun must be one of {', '.join(RERUN_MODES)} (got '{rerun}')")
    check_destination(rerun, rerun_url)  # an unreachable server is bad input, like a bad spec
    res = build(spec)  # bad URDF or spec-vs-arm mismatch: before any directory is made
    run_dir, run_id = new_run_dir(spec, out, logs)
    progress(f"run {run_id}: {spec.name} → {run_dir}")
    shutil.copyfile(spec.path, run_dir / "spec.toml")
    manifest = _manifest(spec, run_id, _now())
    (run_dir / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    write_results(run_dir / "results.json", results_dict(res, "running", None, spec.name))
    status, error = "failed", None
    recorders = []
    try:
        recorders.append(McapRecorder(run_dir / "run.mcap", res.arm.body_names))
        if rerun != "off":
            rrd = run_dir / "run.rrd"
            recorders.append(RerunRecorder(run_id, rerun, rrd, rerun_url, spec.urdf, res.arm.joint_names))
        run_stages(res, _Recording(recorders), progress)
        status = "complete"
    except PipelineError as exc:
        error = str(exc)
    except KeyboardInterrupt:
        error = "interrupted (Ctrl-C)"
    except Exception as exc:  # an unexpected failure must still leave a failed, finished run
        error = f"{type(exc).__name__}: {exc}"
    finally:
        for r in recorders:
            try:
                r.close()
            except Exception as exc:  # noqa: BLE001
                error = error or f"closing {type(r).__name__} failed: {exc}"
                status = "failed"
    figures = write_figures(res, run_dir / "figures")
    doc = results_dict(res, status, error, spec.name)
    if spec.reference.zeta_initial is not None:
        doc["reference_zeta_initial"] = spec.reference.zeta_initial
    write_report(run_dir / "report.md", doc, figures)
    manifest.update(ended=_now(), status=status, stage_seconds=res.durations)
    (run_dir / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    write_results(run_dir / "results.json", doc)
    progress(f"{status}: {run_dir}" + (f" — {error}" if error else ""))
    return RunOutcome(run_dir, status, error, res, doc)
