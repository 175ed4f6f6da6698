"""results.json: the run's numbers as plain JSON (no NaN), from the stage results."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..experiment import ExperimentResult


def _params(p) -> dict:
    return {"a": p.a, "b": p.b, "phi": p.phi, "zeta": p.zeta}


def _search(r) -> dict:
    return {
        "method": r.method,
        "success": r.success,
        "message": r.message,
        "initial": _params(r.initial),
        "converged": _params(r.converged),
        "iterations": r.iterations,
        "zeta_evaluations": r.zeta_evaluations,
        "gradient_evaluations": r.gradient_evaluations,
        "tolerance": r.tolerance,
        "area": r.area,
        "encloses_curvature_zero": r.check.encloses_curvature_zero,
        "min_abs_det_jacobian": r.check.min_abs_det_jacobian,
        "initial_encloses_curvature_zero": r.initial_check.encloses_curvature_zero,
        "initial_min_abs_det_jacobian": r.initial_check.min_abs_det_jacobian,
    }


def _simulation(s) -> dict:
    return {
        "theta0_drift_per_cycle": s.theta0_drift_per_cycle,
        "ee_drift_per_cycle": s.ee_drift_per_cycle,
        "max_momentum": s.max_momentum,
        "max_com_drift": s.max_com_drift,
        "theta0_change_per_cycle": s.theta0_change_per_cycle.tolist(),
        "ee_closure_per_cycle": s.ee_closure_per_cycle.tolist(),
        "integrator": s.integrator,
    }


def _tracking(t) -> dict:
    return {
        "success": t.success,
        "message": t.message,
        "cycles": t.cycles,
        "gain": t.gain,
        "joint_drift": t.joint_drift.tolist(),
        "max_tracking_error": t.max_tracking_error,
        "min_abs_det_jacobian": t.min_abs_det_jacobian,
        "state_per_cycle": t.state_per_cycle.tolist(),
    }


def results_dict(res: ExperimentResult | None, status: str, error: str | None, spec_name: str) -> dict:
    """The results.json document; sections appear as their stages completed."""
    out: dict = {"status": status, "error": error, "experiment": spec_name}
    if res is None:
        return out
    arm = res.arm
    out["robot"] = {
        "urdf": str(res.spec.urdf),
        "end_effector": arm.end_effector,
        "joints": list(arm.joint_names),
        "bodies": [{"name": b.name, "mass": b.mass, "izz": b.izz} for b in arm.bodies],
        "total_mass": arm.total_mass,
    }
    if res.maps is not None:
        out["maps"] = {
            "grid": len(res.maps.axis),
            "curvature_zero_lines": len(res.maps.curvature_zero),
            "singular_lines": len(res.maps.singular_set),
        }
    if res.search is not None:
        section = _search(res.search)
        section["zeta_surface"] = res.zeta_surface
        if res.alternative_search is not None:
            section["alternative"] = _search(res.alternative_search)
        if res.reference is not None:
            ref = res.reference
            section["reference"] = {
                "a": ref.loop.a, "b": ref.loop.b, "phi": ref.loop.phi, "zeta": ref.zeta,
                "encloses_curvature_zero": ref.check.encloses_curvature_zero,
                "min_abs_det_jacobian": ref.check.min_abs_det_jacobian,
            }
        out["loop_search"] = section
    if res.simulation:
        out["simulation"] = {"cycles": res.spec.simulation_cycles, "period": res.spec.period}
        out["simulation"].update({name: _simulation(s) for name, s in res.simulation.items()})
    if res.tracking is not None:
        out["tracking"] = _tracking(res.tracking)
        if res.contrast is not None:
            out["tracking"]["circle"] = _tracking(res.contrast)
    return out


def _check_finite(node, where="results"):
    if isinstance(node, float) and not math.isfinite(node):
        raise ValueError(f"{where} is not a finite number ({node})")
    if isinstance(node, dict):
        for k, v in node.items():
            _check_finite(v, f"{where}.{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _check_finite(v, f"{where}[{i}]")


def write_results(path: Path, document: dict) -> None:
    """Write results.json; a non-finite number is an error, never written as NaN."""
    _check_finite(document)
    path.write_text(json.dumps(document, indent=2, allow_nan=False) + "\n")
