"""Experiment specs: TOML files, validated completely before any work starts.

Every key is checked for presence, type and range; a problem raises
:class:`~pipeline.errors.SpecError` naming it as ``section.key`` (``loop.a must be > 0``).
Paths are relative to the spec file. See ``experiments/paper.toml`` for every key.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .errors import SpecError
from .search import METHODS, METRICS

_NUMBER = (int, float)


def _num(value, where, *, gt=None, ge=None, le=None, integer=False):
    if isinstance(value, bool) or not isinstance(value, int if integer else _NUMBER):
        raise SpecError(f"{where} must be {'an integer' if integer else 'a number'} (got {value!r})")
    if gt is not None and not value > gt:
        raise SpecError(f"{where} must be > {gt} (got {value})")
    if ge is not None and not value >= ge:
        raise SpecError(f"{where} must be >= {ge} (got {value})")
    if le is not None and not value <= le:
        raise SpecError(f"{where} must be <= {le} (got {value})")
    return int(value) if integer else float(value)


def _numbers(value, where, length=None):
    if not isinstance(value, list) or not value:
        raise SpecError(f"{where} must be a list of numbers (got {value!r})")
    out = [_num(x, f"{where}[{i}]") for i, x in enumerate(value)]
    if length is not None and len(out) != length:
        raise SpecError(f"{where} must have {length} values (got {len(out)})")
    return tuple(out)


def _str(value, where, choices=None):
    if not isinstance(value, str) or not value:
        raise SpecError(f"{where} must be a non-empty string (got {value!r})")
    if choices and value not in choices:
        raise SpecError(f"{where} must be one of {', '.join(choices)} (got '{value}')")
    return value


@dataclass(frozen=True)
class SearchSpec:
    method: str = "newton"
    tolerance: float = 1e-10
    max_iterations: int | None = None
    gain: float = 0.25
    metric: str = "log"


@dataclass(frozen=True)
class Reference:
    """Published numbers a report shows beside the run's (the note's, for the paper spec)."""

    zeta_initial: float | None = None
    converged: tuple[float, float, float] | None = None  #: a, b, phi of the published loop


@dataclass(frozen=True)
class Spec:
    path: Path
    name: str
    description: str
    urdf: Path
    end_effector: str
    theta: tuple[float, ...]
    base: tuple[float, float, float]
    a: float
    b: float
    phi: float
    plane: tuple[int, int]  #: 0-based joint indices of the loop plane
    search: SearchSpec
    map_grid: int
    simulation_cycles: int
    period: float
    samples_per_cycle: int
    tracking_cycles: int
    tracking_gain: float
    circle_center: tuple[float, float] | None  #: offset of the contrast circle's centre from x_E(0), m
    reference: Reference = field(default_factory=Reference)


_SCHEMA = {
    "experiment": {"name", "description"},
    "robot": {"urdf", "end_effector"},
    "start": {"theta", "base"},
    "loop": {"a", "b", "phi", "plane"},
    "search": {"method", "tolerance", "max_iterations", "gain", "metric"},
    "maps": {"grid"},
    "simulation": {"cycles", "period", "samples_per_cycle"},
    "tracking": {"cycles", "gain", "circle_center"},
    "reference": {"zeta_initial", "a", "b", "phi"},
}
_REQUIRED = {"experiment": {"name"}, "robot": {"urdf"}, "start": {"theta"}, "loop": {"a", "b", "phi"}}


def parse_spec(data: dict, path: Path) -> Spec:
    """Validate a parsed TOML document (``path`` anchors relative paths and messages)."""
    for section, table in data.items():
        if section not in _SCHEMA:
            raise SpecError(f"{path}: unknown section [{section}] (known: {', '.join(_SCHEMA)})")
        if not isinstance(table, dict):
            raise SpecError(f"{path}: {section} must be a table [{section}]")
        for key in table:
            if key not in _SCHEMA[section]:
                raise SpecError(f"{path}: unknown key {section}.{key}")
    for section, keys in _REQUIRED.items():
        for key in sorted(keys):
            if key not in data.get(section, {}):
                raise SpecError(f"{path}: missing required key {section}.{key}")
    exp, robot, start, loop = data["experiment"], data["robot"], data["start"], data["loop"]
    search, maps = data.get("search", {}), data.get("maps", {})
    sim, trk, ref = data.get("simulation", {}), data.get("tracking", {}), data.get("reference", {})

    name = _str(exp["name"], "experiment.name")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise SpecError(f"experiment.name must use only letters, digits, '_', '-', '.' (got '{name}')")
    urdf = Path(_str(robot["urdf"], "robot.urdf"))
    if not urdf.is_absolute():
        urdf = (path.parent / urdf).resolve()
    theta = _numbers(start["theta"], "start.theta")
    plane = tuple(_num(x, f"loop.plane[{i}]", ge=1, integer=True) for i, x in enumerate(loop.get("plane", [1, 2])))
    if len(plane) != 2 or plane[0] == plane[1]:
        raise SpecError(f"loop.plane must name two different joints, 1-based (got {list(plane)})")
    if max(plane) > len(theta):
        raise SpecError(f"loop.plane joint {max(plane)} is beyond start.theta's {len(theta)} joints")
    max_it = search.get("max_iterations")
    ref_params = [k for k in ("a", "b", "phi") if k in ref]
    if ref_params and len(ref_params) != 3:
        raise SpecError("reference.a, reference.b and reference.phi go together")
    return Spec(
        path=path,
        name=name,
        description=_str(exp["description"], "experiment.description") if "description" in exp else "",
        urdf=urdf,
        end_effector=_str(robot.get("end_effector", "end_effector"), "robot.end_effector"),
        theta=theta,
        base=_numbers(start.get("base", [0.0, 0.0, 0.0]), "start.base", 3),
        a=_num(loop["a"], "loop.a", gt=0),
        b=_num(loop["b"], "loop.b", gt=0),
        phi=_num(loop["phi"], "loop.phi"),
        plane=(plane[0] - 1, plane[1] - 1),
        search=SearchSpec(
            method=_str(search.get("method", "newton"), "search.method", METHODS),
            tolerance=_num(search.get("tolerance", 1e-10), "search.tolerance", gt=0),
            max_iterations=None if max_it is None else _num(max_it, "search.max_iterations", ge=1, integer=True),
            gain=_num(search.get("gain", 0.25), "search.gain", gt=0, le=1),
            metric=_str(search.get("metric", "log"), "search.metric", METRICS),
        ),
        map_grid=_num(maps.get("grid", 121), "maps.grid", ge=8, integer=True),
        simulation_cycles=_num(sim.get("cycles", 20), "simulation.cycles", ge=1, integer=True),
        period=_num(sim.get("period", 1.0), "simulation.period", gt=0),
        samples_per_cycle=_num(sim.get("samples_per_cycle", 100), "simulation.samples_per_cycle", ge=4, integer=True),
        tracking_cycles=_num(trk.get("cycles", 10), "tracking.cycles", ge=1, integer=True),
        tracking_gain=_num(trk.get("gain", 0.0), "tracking.gain", ge=0),
        circle_center=_numbers(trk["circle_center"], "tracking.circle_center", 2) if "circle_center" in trk else None,
        reference=Reference(
            zeta_initial=_num(ref["zeta_initial"], "reference.zeta_initial") if "zeta_initial" in ref else None,
            converged=tuple(_num(ref[k], f"reference.{k}") for k in ("a", "b", "phi")) if ref_params else None,
        ),
    )


def load_spec(path: str | Path) -> Spec:
    """Read and validate a spec file."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"spec file not found: {path}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML ({exc})") from None
    return parse_spec(data, path.resolve())


def check_against_arm(spec: Spec, joint_count: int) -> None:
    """The checks that need the arm: start.theta must give every joint an angle."""
    if len(spec.theta) != joint_count:
        raise SpecError(
            f"start.theta has {len(spec.theta)} values but the arm {spec.urdf.name} has {joint_count} joints"
        )
