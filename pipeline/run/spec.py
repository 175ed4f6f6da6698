"""Experiment specs: TOML files, validated completely before any work starts.

A spec is one table per section; each table is a frozen dataclass (:data:`SECTIONS`; the stage
settings come from :mod:`pipeline.settings`, the loop family's own keys from its module) and
one walker, :func:`pipeline.schema.parse_table`, checks them all: presence, type, finiteness,
bounds and choices. A problem raises :class:`~pipeline.errors.SpecError` naming it as
``section.key`` (``loop.a must be > 0``). Paths are relative to the spec file. Validating a spec
imports neither Pinocchio nor the stages. ``python -m pipeline keys`` lists every key.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpecError
from ..loops import FAMILIES
from ..loops.joint_fourier import JointFourierFamily
from ..model.urdf import MAX_LINKS, MODELS, TASKS, ArmDescription, describe_urdf
from ..registry import LAWS
from ..schema import (
    ANGLE_BOUND,
    MOMENTUM_BOUND,
    POSITION_BOUND,
    REQUIRED,
    describe_table,
    dump_toml,
    key,
    parse_table,
    table_keys,
)
from ..settings import (
    Conditions,
    MapSettings,
    PlantSettings,
    RobustnessSettings,
    SearchSettings,
    SimulationSettings,
    TrackingSettings,
)
from .sweep_plan import MAX_SAMPLED_NUMBERS, MAX_TASKS, SweepPlan, numeric_keys, parse_sweep


@dataclass(frozen=True)
class ExperimentTable:
    """``[experiment]``."""

    name: str = key(
        REQUIRED,
        pattern=r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}",
        doc="run directories go to logs/<name>/ (letters, digits, '_', '-', '.'; not first)",
    )
    description: str = key("", doc="one line for the report")


@dataclass(frozen=True)
class RobotTable:
    """``[robot]``."""

    urdf: str = key(REQUIRED, doc="the arm's URDF, relative to the spec file")
    end_effector: str | tuple[str, ...] = key(
        "end_effector",
        doc="the link (or joint) whose origin is the end effector, or a list of them: J_G stacks their rows "
        "(2k × n planar, 6k × n spatial) and the singularity margin is that of the stack",
    )

    model: str = key(
        "auto",
        choices=MODELS,
        doc="planar (every joint about ±z, every origin in the plane), spatial (any arm: the base's attitude in "
        "SO(3)), or auto: planar where the arm is planar, else spatial",
    )
    locked_joints: Mapping[str, float] | None = key(
        None,
        ge=-ANGLE_BOUND,
        le=ANGLE_BOUND,
        doc="joints frozen at a value, {name = value} [rad, m for a slide] (a gripper's fingers)",
    )
    task: str = key(
        "position",
        choices=TASKS,
        doc="spatial model: the rows of J_G whose σ_min is the singularity margin (each end effector's "
        "velocity, or its whole pose)",
    )

    @property
    def end_effectors(self) -> tuple[str, ...]:
        """Every end effector's frame name, in order."""
        return (self.end_effector,) if isinstance(self.end_effector, str) else self.end_effector

    @property
    def locked(self) -> dict[str, float]:
        """The locked joints and their values (empty where none)."""
        return dict(self.locked_joints or {})


@dataclass(frozen=True)
class StartTable:
    """``[start]``: the configuration at t = 0 (Eq. 13)."""

    theta: tuple[float, ...] = key(
        REQUIRED, ge=-ANGLE_BOUND, le=ANGLE_BOUND, doc="joint angles [rad], one per revolute joint"
    )
    base: tuple[float, ...] = key(
        (0.0, 0.0, 0.0),
        ge=-POSITION_BOUND,
        le=POSITION_BOUND,
        doc="the base's pose: x0 [m], y0 [m], θ0 [rad] in the plane; or, for a spatial arm, x, y, z [m] and a "
        "rotation vector [rad] (six values)",
    )
    momentum: float = key(
        0.0,
        ge=-MOMENTUM_BOUND,
        le=MOMENTUM_BOUND,
        doc="angular momentum L0 about the system CoM [kg·m²/s] (linear momentum stays zero): the base also "
        "turns at L0/I(θ), and the loop search's target is the net turn per cycle",
    )


@dataclass(frozen=True)
class LoopTable:
    """``[loop]``: the initial loop; the family's own keys sit in the same table."""

    family: str = key("ellipse", choices=FAMILIES, doc="the loop family (its keys follow)")
    plane: tuple[int | str, ...] = key(
        (1, 2), length=2, ge=1, le=1000, doc="the two joints the loop moves: 1-based indices or joint names"
    )
    joints: tuple[int | str, ...] | None = key(
        None,
        ge=1,
        le=1000,
        doc="the joints the loop moves, two or more (1-based indices or names; in place of plane): a Fourier "
        "loop in three or more joints needs the spatial model",
    )


@dataclass(frozen=True)
class ReferenceTable:
    """``[reference]``: published numbers the report shows beside the run's."""

    zeta_initial: float | None = key(
        None, ge=-ANGLE_BOUND, le=ANGLE_BOUND, doc="the published ζ of the initial loop [rad]"
    )
    a: float | None = key(None, gt=0, le=math.pi, doc="a published holonomic ellipse (a, b, φ) [rad]")
    b: float | None = key(None, gt=0, le=math.pi, doc="")
    phi: float | None = key(None, ge=-ANGLE_BOUND, le=ANGLE_BOUND, doc="")

    @property
    def loop(self) -> tuple[float, float, float] | None:
        if self.a is None or self.b is None or self.phi is None:
            return None
        return (self.a, self.b, self.phi)


#: every section a spec may have, and the dataclass of its table
SECTIONS: dict[str, type] = {
    "experiment": ExperimentTable,
    "robot": RobotTable,
    "start": StartTable,
    "loop": LoopTable,
    "search": SearchSettings,
    "maps": MapSettings,
    "simulation": SimulationSettings,
    "tracking": TrackingSettings,
    "reference": ReferenceTable,
    "plant": PlantSettings,
    "robustness": RobustnessSettings,
}
REQUIRED_SECTIONS = ("experiment", "robot", "start", "loop")
#: samples of one recorded motion (cycles × samples_per_cycle): about 300 bytes each in memory,
#: and a minute of integration at the paper's rates
MAX_SAMPLES = 200_000
MAX_MUJOCO_STEPS = 2_000_000  #: MuJoCo steps of one loop's cycles


@dataclass(frozen=True)
class Spec:
    """A validated experiment spec: one table object per section."""

    path: Path  #: the spec file (anchors relative paths)
    data: dict[str, dict[str, Any]]  #: the TOML document as parsed
    experiment: ExperimentTable
    robot: RobotTable
    start: StartTable
    loop: LoopTable
    family_table: Any  #: the loop family's own table (e.g. :class:`~pipeline.loops.ellipse.EllipseTable`)
    search: SearchSettings
    maps: MapSettings
    simulation: SimulationSettings
    tracking: TrackingSettings
    law_table: Any  #: the tracking law's own table (None for a law without keys)
    reference: ReferenceTable
    plant: PlantSettings
    robustness: RobustnessSettings
    sweep: SweepPlan | None = None  #: ``[sweep]``: for ``python -m pipeline sweep``; ``run`` runs the base spec

    @property
    def name(self) -> str:
        return self.experiment.name

    @functools.cached_property
    def urdf(self) -> Path:
        return self.resolve(self.robot.urdf)

    @property
    def plant_urdf(self) -> Path | None:
        """The true arm's URDF from ``[plant] urdf`` (a perturbed plant is written into the run directory)."""
        return None if self.plant.urdf is None else self.resolve(self.plant.urdf)

    @property
    def theta(self) -> tuple[float, ...]:
        return self.start.theta

    @functools.cached_property
    def conditions(self) -> Conditions:
        """What every motion starts from and keeps: ``start.base``, ``start.momentum``, ``simulation.period``."""
        return Conditions(self.start.base, self.start.momentum, self.simulation.period)

    @property
    def base(self) -> tuple[float, ...]:
        return self.start.base

    @functools.cached_property
    def description(self) -> ArmDescription:
        """The URDF as ``robot.model`` and ``robot.locked_joints`` read it (validated; no Pinocchio)."""
        return describe_urdf(self.urdf, model=self.robot.model, locked=self.robot.locked)

    @functools.cached_property
    def loop_joints(self) -> tuple[int, ...]:
        """0-based indices of the joints the loop moves (``loop.joints``, else ``loop.plane``; names looked up
        in the arm's depth-first order of its moving joints)."""
        given = self.loop.joints if self.loop.joints is not None else self.loop.plane
        key = "loop.joints" if self.loop.joints is not None else "loop.plane"
        if all(isinstance(j, int) for j in given) and not self.robot.locked:
            out = [int(j) - 1 for j in given]
        else:
            names = [j.name for j in self.description.arm_joints]
            out = []
            for joint in given:
                if isinstance(joint, int):
                    out.append(joint - 1)
                elif joint in names:
                    out.append(names.index(joint))
                elif joint in self.robot.locked:
                    raise SpecError(
                        f"{self.path}: {key} names joint '{joint}', which robot.locked_joints locks: a loop moves "
                        "joints that move (unlock it, or name another)"
                    )
                else:
                    raise SpecError(
                        f"{self.path}: {key} names joint '{joint}', which {self.urdf.name} does not have "
                        f"(its joints: {', '.join(names)})"
                    )
        if len(set(out)) != len(out):
            raise SpecError(f"{self.path}: {key} must name different joints (got {list(given)})")
        return tuple(out)

    @property
    def plane(self) -> tuple[int, int]:
        """0-based joint indices of a two-joint loop's plane."""
        joints = self.loop_joints
        if len(joints) != 2:
            raise SpecError(f"{self.path}: the loop moves {len(joints)} joints; a joint plane is two of them")
        return (joints[0], joints[1])

    def initial_loop(self) -> Any:
        """The spec's loop: a plane loop of its family (two joints), or a Fourier loop in three or more."""
        if len(self.loop_joints) == 2:
            family, p = FAMILIES[self.loop.family].from_table(self.family_table, self.theta, self.plane)
            return family.loop(p)
        table = self.family_table
        family = JointFourierFamily(self.theta, self.loop_joints, table.harmonics)
        return family.loop(np.concatenate([np.ravel(table.cos), np.ravel(table.sin)]))

    def replace(self, values: dict[str, Any]) -> Spec:
        """The spec with keys replaced, ``{"start.theta": [1.8, -0.2], "simulation.cycles": 5}``,
        without its sweep, validated again as a whole: the sections the keys name parsed again, the
        others' table objects kept (each section's are made from it alone), then every check that
        relates sections. The same spec as :func:`parse_spec` of the changed document (tested), for a
        quarter of the cost: a sweep makes one per task. The values not replaced are shared with this
        spec's :attr:`data`, which nothing changes."""
        data = {section: table for section, table in self.data.items() if section != "sweep"}
        named: list[str] = []
        for dotted, value in values.items():
            section, _, name = dotted.partition(".")
            if section not in named:
                named.append(section)
                data[section] = dict(data.get(section, {}))
            data[section][name] = list(value) if isinstance(value, tuple) else value
        if not all(section in SECTIONS for section in named):
            return parse_spec(data, self.path)  # which names the unknown section
        tables = {name: getattr(self, name) for name in _TABLES}
        tables.update(_parse_tables(data, self.path, named))
        return _assemble(data, self.path, tables)

    def as_run(self) -> str:
        """The spec as a TOML document that runs the same from anywhere (the URDF path absolute)."""
        data = copy.deepcopy(self.data)
        data["robot"]["urdf"] = str(self.urdf)
        if self.plant_urdf is not None:
            data["plant"]["urdf"] = str(self.plant_urdf)
        for vary in data.get("sweep", {}).get("vary", []):
            if vary.get("key") == "robot.urdf":
                vary["values"] = [str(self.resolve(v)) for v in vary["values"]]
        return dump_toml(data)

    def resolve(self, path: str) -> Path:
        """A path of the spec, relative to the spec file."""
        p = Path(path)
        return p if p.is_absolute() else (self.path.parent / p).resolve()

    def tasks(self) -> list[tuple[int, Spec]]:
        """Every task of the ``[sweep]`` section as (index, spec), each validated as a whole (once:
        validating the spec already made them)."""
        return self._tasks

    @functools.cached_property
    def _tasks(self) -> list[tuple[int, Spec]]:
        assert self.sweep is not None
        out = []
        for index, values in self.sweep.tasks():
            try:
                out.append((index, self.replace(values)))
            except SpecError as exc:
                shown = ", ".join(f"{k} = {v!r}" for k, v in values.items())
                reason = str(exc).removeprefix(f"{self.path}: ")
                raise SpecError(f"sweep task {index} ({shown}): {reason}") from None
        return out


def parse_spec(data: dict, path: Path) -> Spec:
    """Validate a parsed TOML document (``path`` anchors relative paths and messages)."""
    for section, table in data.items():
        if section not in SECTIONS and section != "sweep":
            raise SpecError(f"{path}: unknown section [{section}] (known: {', '.join(SECTIONS)})")
        if not isinstance(table, dict):
            raise SpecError(f"{path}: {section} must be a table [{section}]")
    for section in REQUIRED_SECTIONS:
        if section not in data:
            raise SpecError(f"{path}: missing required section [{section}]")
    spec = _assemble(data, path, _parse_tables(data, path, SECTIONS))
    if "sweep" not in data:
        return spec
    try:
        known = numeric_keys(SECTIONS, own_tables())
        spec = dataclasses.replace(spec, sweep=parse_sweep(data["sweep"], known))
        spec.tasks()  # every task's spec is valid, before any work
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None
    return spec


_TABLES = (*SECTIONS, "family_table", "law_table")  #: the fields of a spec that hold section tables


def _parse_tables(data: dict, path: Path, sections: Iterable[str]) -> dict[str, Any]:
    """The table objects of ``sections`` of ``data`` (``loop``: its ``loop`` and ``family_table``),
    each validated on its own."""
    tables: dict[str, Any] = {}
    try:
        for section in sections:  # the loop's last, as its checks read no other section
            if section == "tracking":
                tables["tracking"], tables["law_table"] = _tracking_tables(data.get("tracking", {}))
            elif section != "loop":
                tables[section] = parse_table(SECTIONS[section], data.get(section, {}), section)
        if "loop" in sections:
            raw_loop = data["loop"]
            family_name = raw_loop.get("family", "ellipse")
            family = FAMILIES.get(family_name) if isinstance(family_name, str) else None
            if family is None:
                parse_table(LoopTable, {"family": family_name}, "loop")  # names the known families
                raise SpecError(f"loop.family must be one of {', '.join(FAMILIES)} (got {family_name!r})")
            own = table_keys(family.Table)
            tables["loop"] = parse_table(LoopTable, raw_loop, "loop", ignore=own)
            if "plane" in raw_loop and "joints" in raw_loop:
                raise SpecError("loop takes plane (two joints) or joints (two or more), not both")
            family_table = parse_table(family.Table, {k: v for k, v in raw_loop.items() if k in own}, "loop")
            check = getattr(family_table, "axes", None)  # the ellipse's axes at a given area (a spec error if
            if callable(check):  # they cannot)
                check()
            tables["family_table"] = family_table
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None
    return tables


def own_tables() -> list[tuple[str, type]]:
    """The tables of their own that sit in a section: each loop family's in ``[loop]``, each tracking law's
    in ``[tracking]``."""
    laws = [getattr(LAWS[name], "Table", None) for name in LAWS]
    return [("loop", family.Table) for family in FAMILIES.values()] + [("tracking", t) for t in laws if t is not None]


def _tracking_tables(raw: Any) -> tuple[TrackingSettings, Any]:
    """``[tracking]``: its keys, and the tracking law's own (:data:`~pipeline.registry.LAWS`; the law's
    ``Table``, None for a law without keys), each checked on its own."""
    name = raw.get("law", "pseudoinverse") if isinstance(raw, dict) else None
    law = LAWS[name] if isinstance(name, str) and name in LAWS else None
    table = getattr(law, "Table", None)
    own = table_keys(table) if table is not None else ()
    settings = parse_table(TrackingSettings, raw, "tracking", ignore=own)  # names an unknown law
    if table is None:
        return settings, None
    return settings, parse_table(table, {k: v for k, v in raw.items() if k in own}, "tracking")


def _assemble(data: dict, path: Path, tables: dict[str, Any]) -> Spec:
    """The spec of every section's table object (:func:`_parse_tables`), after the checks that relate
    sections to one another (each raises a :class:`SpecError` naming the file)."""
    try:
        for check in (_check_plane, _check_work, _check_end_effectors, _check_tracking, _check_plant):
            check(tables)
        if "plant" in data:
            _check_plant_given(tables)
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None
    return Spec(path=path, data=data, **tables)


def _check_plane(tables: dict[str, Any]) -> None:
    loop = tables["loop"]
    joints, name = (loop.joints, "loop.joints") if loop.joints is not None else (loop.plane, "loop.plane")
    if len(joints) < 2 or len(set(joints)) != len(joints):
        raise SpecError(f"{name} must name two or more different joints, 1-based or by name (got {list(joints)})")
    if len(joints) > 2 and loop.family != "fourier":
        raise SpecError(
            f'{name} names {len(joints)} joints: a loop in three or more joints is of family = "fourier" '
            f"(the {loop.family} family is a loop in a joint plane)"
        )
    rows = getattr(tables["family_table"], "cos", None)
    if rows is not None and len(rows) != len(joints):
        raise SpecError(f"loop.cos and loop.sin need one row per loop joint ({len(joints)}), got {len(rows)}")
    theta = tables["start"].theta
    numbers = [j for j in joints if isinstance(j, int)]
    if numbers and max(numbers) > len(theta):
        raise SpecError(f"{name} joint {max(numbers)} is beyond start.theta's {len(theta)} joints")
    if len(tables["start"].base) not in (3, 6):
        raise SpecError(
            f"start.base takes 3 values (x0 [m], y0 [m], θ0 [rad]) or, for a spatial arm, 6 (x, y, z [m] and a "
            f"rotation vector [rad]); got {len(tables['start'].base)}"
        )
    lo, hi = tables["search"].aspect
    if not lo < hi:
        raise SpecError(f"search.aspect must be [low, high] with low < high (got [{lo:g}, {hi:g}])")
    reference = tables["reference"]
    given = [k for k in ("a", "b", "phi") if getattr(reference, k) is not None]
    if given and len(given) != 3:
        raise SpecError("reference.a, reference.b and reference.phi go together")


def _check_work(tables: dict[str, Any]) -> None:
    """The samples of a motion, and a MuJoCo simulation's steps, within what a run can hold and finish."""
    for section in ("simulation", "tracking"):
        table = tables[section]
        if table.cycles * table.samples_per_cycle > MAX_SAMPLES:
            raise SpecError(
                f"{section}.cycles × {section}.samples_per_cycle = {table.cycles * table.samples_per_cycle} "
                f"samples; at most {MAX_SAMPLES} fit a run (lower either)"
            )
    sim, rob = tables["simulation"], tables["robustness"]
    if sim.engine == "mujoco" and sim.steps > MAX_MUJOCO_STEPS:
        raise SpecError(
            f"simulation.cycles × simulation.period / simulation.timestep = {sim.steps} MuJoCo steps per "
            f"loop; at most {MAX_MUJOCO_STEPS} finish in reasonable time (about 1 s of CPU per 40,000): lower the "
            "cycles or the period, or raise the timestep"
        )
    if tables["plant"].engine == "mujoco":  # the robustness stage's cycles, every one on the plant in MuJoCo
        cycles = rob.cycles + rob.correction_cycles + rob.hold_cycles
        continuous = rob.operation == "continuous"
        cycle = sim.period + (rob.closing_time if continuous else 0.0)
        steps = math.ceil(cycles * cycle / sim.timestep)
        if steps > MAX_MUJOCO_STEPS:
            raise SpecError(
                f"(robustness.cycles + robustness.correction_cycles + robustness.hold_cycles) × (simulation.period"
                f"{' + robustness.closing_time' if continuous else ''}) / simulation.timestep = {steps} MuJoCo steps "
                f"on the plant; at most {MAX_MUJOCO_STEPS} finish in reasonable time (about 1 s of CPU per 40,000): "
                "lower the cycles or the period, or raise the timestep"
            )
        if continuous and rob.closing_time > 0 and math.sqrt(rob.closing_kp) * sim.timestep > 1:
            raise SpecError(
                f"√robustness.closing_kp × simulation.timestep = {math.sqrt(rob.closing_kp) * sim.timestep:.3g}: the "
                "closing hold's gains are too stiff for the step (RK4 needs it at most 1); lower robustness.closing_kp "
                "or simulation.timestep"
            )


def _check_end_effectors(tables: dict[str, Any]) -> None:
    ends, tracking = tables["robot"].end_effectors, tables["tracking"]
    if len(set(ends)) != len(ends):
        raise SpecError(f"robot.end_effector names a frame twice ({list(ends)})")
    for name in ([tracking.end_effector] if tracking.end_effector else []) + list(tracking.hold or ()):
        if name not in ends:
            raise SpecError(
                f"tracking names end effector '{name}', which is not in robot.end_effector ({', '.join(ends)})"
            )
    if tracking.hold and len(set(tracking.hold)) != len(tracking.hold):
        raise SpecError(f"tracking.hold names an end effector twice ({list(tracking.hold)}); name each once")
    if tracking.hold and (tracking.end_effector or ends[0]) in tracking.hold:
        raise SpecError("tracking.hold holds the end effector that tracks the path; hold the others")


def _check_tracking(tables: dict[str, Any]) -> None:
    center, normal = tables["tracking"].circle_center, tables["tracking"].circle_normal
    if center is not None and len(center) not in (2, 3):
        raise SpecError(
            f"tracking.circle_center must have 2 values (a planar arm) or 3 (a spatial one) (got {len(center)})"
        )
    if normal is not None and not math.hypot(*normal) >= 1e-9:
        raise SpecError(f"tracking.circle_normal must be a direction, not {list(normal)}: give a nonzero vector")
    if center is not None and normal is not None:  # (two values: in the x-y plane)
        cosine = abs(sum(a * b for a, b in zip(center, normal))) / (math.hypot(*center) * math.hypot(*normal) or 1.0)
        if cosine > 1e-9:
            raise SpecError(
                f"tracking.circle_center {list(center)} is not at right angles to tracking.circle_normal "
                f"{list(normal)} (cosine {cosine:.3g}): the centre's offset must lie in the circle's plane"
            )
    if center is not None and math.hypot(*center) < 1e-6:
        raise SpecError(
            f"tracking.circle_center must be an offset of at least 1e-6 m (got {list(center)}): "
            "a circle of radius 0 is not a path"
        )


def _check_plant(tables: dict[str, Any]) -> None:
    plant = tables["plant"]
    if plant.urdf is not None and plant.perturbed:
        raise SpecError("[plant] takes either urdf or the perturbation (mass, izz, com), not both")
    if plant.engine == "kinematic" and (plant.joint_damping or plant.friction or plant.torque_limit is not None):
        raise SpecError('plant.joint_damping, plant.friction and plant.torque_limit need plant.engine = "mujoco"')


def _check_plant_given(tables: dict[str, Any]) -> None:
    """A ``[plant]`` section that says what the plant is."""
    plant = tables["plant"]
    if plant.urdf is None and not plant.perturbed and plant.engine == "kinematic":
        raise SpecError(
            '[plant] needs urdf, or a standard deviation mass, izz or com above 0, or engine = "mujoco" '
            "(the model's own arm under full dynamics)"
        )


MAX_SPEC_BYTES = 1 << 20  #: a spec file's largest size
MAX_SPEC_DEPTH = 8  #: tables and arrays nested in a spec, at most (``[[sweep.vary]]`` ranges need 4)


def load_spec(path: str | Path) -> Spec:
    """Read and validate a spec file."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"spec file not found: {path}")
    size = path.stat().st_size
    if size > MAX_SPEC_BYTES:
        raise SpecError(f"{path}: {size} bytes; a spec is a short text file (at most {MAX_SPEC_BYTES} bytes)")
    try:
        text = path.read_bytes().decode("utf-8")
        data = tomllib.loads(text)
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not a UTF-8 text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise SpecError(
            f"{path}: arrays or tables nested too deeply for TOML's parser (a spec nests at most "
            f"{MAX_SPEC_DEPTH} levels)"
        ) from None
    check_depth(data, path)
    return parse_spec(data, path.resolve())


def check_depth(data: Any, path: Path) -> None:
    """Refuse values nested deeper than :data:`MAX_SPEC_DEPTH` (tables and arrays), naming the key."""
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack:
        value, name, depth = stack.pop()
        if depth > MAX_SPEC_DEPTH:
            raise SpecError(
                f"{path}: {name or 'the spec'} is nested {depth} levels deep; a spec nests at most {MAX_SPEC_DEPTH}"
            )
        if isinstance(value, dict):
            stack += [(v, f"{name}.{k}" if name else str(k), depth + 1) for k, v in value.items()]
        elif isinstance(value, list):
            stack += [(v, f"{name}[{i}]", depth + 1) for i, v in enumerate(value)]


def check_against_arm(spec: Spec, joint_names: Sequence[str], joint_limits: Sequence[Sequence[float]]) -> None:
    """The checks that need the arm: start.theta gives every joint an angle inside its limits."""
    if len(spec.theta) != len(joint_names):
        raise SpecError(
            f"start.theta has {len(spec.theta)} values but the arm {spec.urdf.name} has {len(joint_names)} joints"
        )
    offset = spec.tracking.start_offset
    if offset is not None and len(offset) != len(joint_names):
        raise SpecError(
            f"tracking.start_offset has {len(offset)} values but the arm {spec.urdf.name} has {len(joint_names)} joints"
        )
    for k, (name, theta, (lo, hi)) in enumerate(zip(joint_names, spec.theta, joint_limits)):
        if not lo <= theta <= hi:
            raise SpecError(
                f"start.theta[{k}] = {theta:g} rad is outside joint '{name}''s limits "
                f"[{lo:g}, {hi:g}] rad in {spec.urdf.name}"
            )


def check_urdfs(spec: Spec) -> tuple[str, ...]:
    """The checks of the spec's URDFs that need no Pinocchio, for a command to make before it starts
    anything: each one in the spec's model (:func:`pipeline.model.urdf.describe_urdf`), the spec against
    the arm's joints (:func:`check_against_arm`) and against its model (:func:`check_model`). Loading the
    arm repeats them. Returns the URDFs' warnings (what they give that the model loads as it is)."""

    description = spec.description
    for name in spec.robot.end_effectors:
        if name in description.base_fixed:
            raise SpecError(
                f"robot.end_effector '{name}' is fixed to the base '{description.base_link}' of "
                f"{spec.urdf.name}: no joint moves it; name a link the arm carries"
            )
    joints = description.arm_joints
    check_against_arm(spec, [j.name for j in joints], [j.bounds for j in joints])
    spec.loop_joints  # noqa: B018 (joint names in the loop are looked up here, before any work)
    check_model(spec, description.model)
    warnings = description.warnings
    if spec.plant_urdf is not None:
        warnings += describe_urdf(spec.plant_urdf).warnings
    return warnings


def check_model(spec: Spec, model: str) -> None:
    """The keys that belong to one model: a spatial arm's loops in any joints, its target rotation, its 3-D
    base pose; a planar arm's target turn, its angular momentum, the planar search's methods."""
    s, where, tracking = spec.search, f"{spec.path}: ", spec.tracking
    circle = len(tracking.circle_center) if tracking.circle_center is not None else None  # 2 on a spatial arm: z = 0
    if model == "planar":
        if circle == 3 or tracking.circle_normal is not None:
            key = "tracking.circle_normal" if tracking.circle_normal is not None else "tracking.circle_center of 3"
            raise SpecError(
                f"{where}{key} is for a spatial arm's circle in space; a planar arm's circle lies in the plane "
                "(tracking.circle_center with two values)"
            )
        if len(spec.loop_joints) > 2:
            raise SpecError(
                f"{where}the loop moves {len(spec.loop_joints)} joints: a planar arm's loops lie in a joint plane "
                '(two joints); robot.model = "spatial" takes loops in three or more'
            )
        if any(s.target_rotation) or len(spec.start.base) != 3:
            key = "search.target_rotation" if any(s.target_rotation) else "start.base with six values"
            raise SpecError(f'{where}{key} is for a spatial arm (robot.model = "spatial"); this arm is planar')
        return
    refused = {
        "search.target_zeta": (s.target_zeta != 0, "the spatial search's target is search.target_rotation"),
        "start.momentum": (spec.start.momentum != 0, "a spatial arm runs at zero momentum in this release"),
        "search.method": (s.method != "newton", 'the spatial search is Gauss–Newton (search.method = "newton")'),
        "search.select": (s.select == "optimal", "the optimal loop is the planar search's (nearest, safest, first)"),
        "tracking.start_offset": (
            tracking.start_offset is not None,
            "tracking in 3-D starts on the loop in this release (the start's base offset would turn the base every "
            "cycle, which the repetitive law corrects on a planar arm only)",
        ),
    }
    for key_name, (bad, why) in refused.items():
        if bad:
            raise SpecError(f"{where}{key_name} is not for a spatial arm: {why}")


def describe_keys() -> str:
    """Every section's keys with defaults, bounds and units (``python -m pipeline keys``)."""
    lines = []
    for section, cls in SECTIONS.items():
        lines += [f"[{section}]"] + ["  " + line for line in describe_table(cls, section)]
        if section == "loop":
            for name, family in FAMILIES.items():
                lines += [f'  # family = "{name}":'] + ["  " + line for line in describe_table(family.Table, "loop")]
        if section == "tracking":
            for name in LAWS:
                table = getattr(LAWS[name], "Table", None)
                if table is not None:
                    lines += [f'  # law = "{name}":'] + ["  " + line for line in describe_table(table, "tracking")]
    lines += [
        "# the work a spec may ask for, checked before any work (a spec beyond a bound is refused by name):",
        f"#   the URDF: at most {MAX_LINKS} links",
        f"#   [simulation], [tracking]: cycles × samples_per_cycle ≤ {MAX_SAMPLES} samples",
        f"#   MuJoCo: simulation.cycles × simulation.period / simulation.timestep ≤ {MAX_MUJOCO_STEPS} steps a loop; "
        "the robustness stage's cycles on a MuJoCo plant the same, each with its robustness.closing_time",
        f"#   [sweep]: at most {MAX_TASKS} tasks; a samples table at most {MAX_SAMPLED_NUMBERS} numbers "
        "(count × elements)",
    ]
    return "\n".join(lines)
