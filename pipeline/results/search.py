"""The loop search's results: the checks of a loop, a search's iterates and root, the traced
ζ = target set, the selection and its outcome, and the stage that holds them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..loops.ellipse import ZetaCurve
from ..loops.family import PlaneLoop
from ..serialize import OMIT, SPREAD, Entry, present, to_json
from ..words import NO_SINGULAR, distance, finite


@dataclass(frozen=True)
class LoopCheck:
    """The Proposition of Sec. II and the singularity condition of Sec. IV for one loop."""

    encloses_curvature_zero: bool  #: F takes both signs (or zero) inside the loop
    singularity_margin: float  #: smallest |det J_G| [m²/rad²] (σ_min [m/rad] for n > 2) on the loop
    crosses_singularity: bool
    clearance: float  #: rad, joint-space distance from the singular set (:mod:`pipeline.model.clearance`)
    within_limits: bool  #: every joint inside its URDF limits along the loop

    JSON: ClassVar[tuple[Entry, ...]] = (
        "encloses_curvature_zero",
        "singularity_margin",
        "crosses_singularity",
        ("clearance", lambda c: finite(c.clearance)),
        "within_limits",
    )


def loop_json(loop: PlaneLoop, zeta: float) -> dict[str, Any]:
    """A loop as results.json holds it: its family, its parameters by name, ζ, whether it is simple
    and its signed area; a loop that crosses itself has no enclosed area (``area`` null) and carries
    its winding-weighted area ∮ θ_p dθ_q as ``winding_area`` instead."""
    simple = loop.simple
    out = {"family": loop.family, **loop.describe(), "zeta": zeta, "area": loop.area if simple else None}
    out["simple"] = simple
    if not simple:
        out["winding_area"] = loop.area
    return out


def empty_loop_json(loop: PlaneLoop) -> dict[str, Any]:
    """The keys of :func:`loop_json` for ``loop``'s family, every value null: where a search has no loop
    to give, a record holds no number (never the initial loop's)."""
    return dict.fromkeys(["family", *loop.describe(), "zeta", "area", "simple"]) | {"family": loop.family}


@dataclass
class SearchIterates:
    """Every iterate of a search, for the recorders."""

    params: list[np.ndarray] = field(default_factory=list)  #: the family parameters p of each iterate
    zeta: list[float] = field(default_factory=list)  #: rad
    evaluations: list[int] = field(default_factory=list)  #: ζ evaluations so far

    def add(self, params: np.ndarray, zeta: float, evaluations: int) -> None:
        self.params.append(np.array(params, float))
        self.zeta.append(float(zeta))
        self.evaluations.append(int(evaluations))


@dataclass
class LoopSearchResult:
    """What a loop search returns (fields in the manner of scipy's OptimizeResult)."""

    method: str
    success: bool
    message: str
    initial_loop: PlaneLoop
    loop: PlaneLoop  #: the last iterate (the holonomic loop when success)
    initial_zeta: float  #: rad
    zeta: float  #: rad, of ``loop``
    nit: int  #: iterations
    nfev: int  #: ζ values computed (a ``newton`` evaluation includes its gradient)
    njev: int  #: exact gradients from the boundary flux (``newton`` only)
    tolerance: float
    initial_check: LoopCheck
    check: LoopCheck  #: of ``loop``
    iterates: SearchIterates
    parameter_names: tuple[str, ...]  #: names of the entries of each iterate's parameters

    @property
    def area(self) -> float:
        """The signed area kept by the search, rad²."""
        return self.initial_loop.area

    JSON: ClassVar[tuple[Entry, ...]] = (
        "method",
        "success",
        "message",
        ("family", lambda r: r.loop.family),
        ("initial", lambda r: loop_json(r.initial_loop, r.initial_zeta)),
        # a search that did not converge has no converged loop: its last iterate under its own name
        ("converged", lambda r: loop_json(r.loop, r.zeta) if r.success else empty_loop_json(r.loop)),
        ("last_iterate", lambda r: OMIT if r.success else loop_json(r.loop, r.zeta)),
        ("iterations", "nit"),
        ("zeta_evaluations", "nfev"),
        ("gradient_evaluations", "njev"),
        "tolerance",
        "area",
        "check",
        "initial_check",
    )


#: what a loop search found, in the order of how much it has to give
OUTCOMES = ("safe", "below_margin", "no_root", "singular")


class OutcomeWords:
    """What a selection's outcome says, for a class with ``outcome``, ``message``, ``check`` (its
    ``clearance``), ``start_clearance``, ``min_clearance`` and ``margin_label`` (the planar and the spatial
    selection)."""

    outcome: str
    message: str
    check: Any
    start_clearance: float
    min_clearance: float
    margin_label: str

    @property
    def success(self) -> bool:
        return self.outcome == "safe"

    @property
    def runnable(self) -> bool:
        """Whether the later stages run on :attr:`loop` (``safe`` or ``below_margin``)."""
        return self.outcome in ("safe", "below_margin")

    @property
    def clearance(self) -> float:
        return self.check.clearance

    @property
    def summary(self) -> str:
        """The outcome in words, for the stage line, the report and the events."""
        start = f"the start itself is {distance(self.start_clearance)} from {self.margin_label} = 0"
        if self.outcome == "safe" and not math.isfinite(self.clearance):
            return f"safe: {_no_clearance(self)}"
        if self.outcome == "safe":
            return f"safe: clearance {self.clearance:.3g} rad ≥ the {self.min_clearance:g} rad margin"
        if self.outcome == "below_margin":
            kept = f"the clearest loop keeps {distance(self.clearance)}"
            return f"below the {self.min_clearance:g} rad margin: {kept}; {start}"
        return f"{self.outcome.replace('_', ' ')}: {self.message}" + (
            f"; {start}" if self.outcome == "singular" else ""
        )


def _no_clearance(selection: Any) -> str:
    """Why the selected loop's clearance has no value, in words."""
    return f"{NO_SINGULAR} ({selection.margin_label} ≠ 0 everywhere there)"


def _unbounded(selection: Any) -> bool:
    """Whether the selected loop's plane holds no singular configuration (its clearance has no value)."""
    return selection.runnable and math.isinf(selection.clearance)


@dataclass
class Selection(OutcomeWords):
    """The loop the later stages run, and what it is (in the manner of scipy's ``OptimizeResult``).

    ``outcome`` is one of :data:`OUTCOMES`:

    - ``"safe"``: ζ at the target, clearance ≥ ``search.min_clearance``, inside the joint limits;
    - ``"below_margin"``: loops reach the target and stay off the singular set, but none keeps the
      margin: the clearest is selected and the later stages run on it;
    - ``"no_root"``: no loop of the family reaches the target (or the search did not get there);
    - ``"singular"``: every loop that does meets the singular set or leaves the joint limits.

    ``success`` is true only for ``"safe"``. For ``"no_root"`` and ``"singular"`` ``loop`` is the
    search's last iterate, kept for drawing; no record holds its numbers as a result.
    """

    mode: str  #: "nearest", "safest", "first" or "optimal"
    outcome: str
    message: str
    loop: PlaneLoop
    zeta: float  #: rad
    check: LoopCheck  #: with the loop's clearance [rad] and whether it keeps inside the joint limits
    start_clearance: float = math.nan  #: rad, the start's distance from the singular set (no loop keeps more)
    min_clearance: float = 0.0  #: rad, ``search.min_clearance``: the clearance a safe loop keeps
    margin_label: str = (
        "det J_G"  #: the singularity margin's quantity (det J_G or σ_min(J_G)), whose zeros the clearance is from
    )
    best_ellipse_clearance: float | None = None  #: for "optimal": the safest Eq. (8) ellipse of the same area [rad]
    #: rad, with angular momentum: the base's net turn per cycle, ζ plus its dynamic part, which the search
    #: drives to the target (``zeta`` is then ζ alone); None without
    net_turn: float | None = None

    JSON: ClassVar[tuple[Entry, ...]] = (
        ("select", "mode"),
        "outcome",
        "summary",
        "success",
        "message",
        ("start_clearance", lambda s: finite(s.start_clearance)),
        ("clearance_note", lambda s: _no_clearance(s) if _unbounded(s) else OMIT),
        ("best_ellipse_clearance", lambda s: finite(s.best_ellipse_clearance)),
    )


@dataclass(frozen=True)
class ReferenceLoop:
    """A published loop (the note's ellipse II), evaluated on this arm."""

    loop: PlaneLoop
    zeta: float
    check: LoopCheck
    net_turn: float | None = None  #: rad per cycle, ζ + L0 ∫ dt/I with angular momentum (else None)

    JSON: ClassVar[tuple[Entry, ...]] = (
        (SPREAD, lambda r: loop_json(r.loop, r.zeta)),
        ("net_turn", lambda r: OMIT if r.net_turn is None else r.net_turn),
        "check",
    )


@dataclass
class SearchStage:
    """The loop search stage: the method's first root, the other method for comparison, the traced
    ζ = target set, the selected loop, and the reference."""

    section: ClassVar[str] = "loop_search"  #: its key in results.json

    result: LoopSearchResult  #: the method's first root
    alternative: LoopSearchResult | None
    reference: ReferenceLoop | None
    zeta_surface: float | None  #: ζ of the selected loop by the surface integral, rad
    curve: ZetaCurve | None = None
    selection: Selection | None = None
    alternative_skipped: str | None = None  #: why the comparison was not run, in words (None: it ran, or none asked)

    @property
    def loop(self) -> PlaneLoop:
        """The loop the later stages run: the selected one (the first root before selection)."""
        return self.selection.loop if self.selection is not None else self.result.loop

    @property
    def selected(self) -> PlaneLoop | None:
        """The loop the later stages run, or None where the search found none (``no_root``, ``singular``)."""
        if self.selection is None:
            return self.result.loop if self.result.success else None
        return self.selection.loop if self.selection.runnable else None

    JSON: ClassVar[tuple[Entry, ...]] = (
        ("method", lambda st: st.result.method),
        ("family", lambda st: st.result.loop.family),
        ("initial", lambda st: loop_json(st.result.initial_loop, st.result.initial_zeta)),
        ("tolerance", lambda st: st.result.tolerance),
        ("area", lambda st: st.result.area),
        ("first", "result"),
        (SPREAD, present("selection")),
        ("converged", lambda st: OMIT if st.selection is None else _selected_loop_json(st.selection)),
        ("check", lambda st: OMIT if st.selection is None else _selected_check_json(st.selection)),
        "zeta_surface",
        ("curve", present("curve")),
        ("alternative", present("alternative")),
        ("alternative_skipped", present("alternative_skipped")),
        ("reference", present("reference")),
    )


def _selected_loop_json(selection: Selection) -> dict[str, Any]:
    """The selected loop with its clearance; where there is no loop to run, its keys with no numbers
    (never the initial or the last-tried loop's)."""
    turn = {} if selection.net_turn is None else {"net_turn": selection.net_turn if selection.runnable else None}
    if selection.runnable:
        return {**loop_json(selection.loop, selection.zeta), **turn, "clearance": finite(selection.clearance)}
    return {**empty_loop_json(selection.loop), **turn, "clearance": None}


def _selected_check_json(selection: Selection) -> dict[str, Any]:
    """The selected loop's check; its keys with no values where there is no loop to run."""
    check = to_json(selection.check)
    return check if selection.runnable else dict.fromkeys(check)


@dataclass(frozen=True)
class Searched:
    """What a block of starts computed for one start's search stage (:mod:`pipeline.sweep.block`): the
    first root, the traced set (None where the stage traces none), the start's clearance [rad], and
    the selection and ζ of the selected loop by the surface integral [rad] where the block made them
    (None: the stage makes them)."""

    first: LoopSearchResult
    curve: ZetaCurve | None
    start_clearance: float
    selection: Selection | None = None
    zeta_surface: float | None = None
