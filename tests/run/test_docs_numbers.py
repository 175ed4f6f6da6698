"""The numbers docs/ gives for the shipped specs are the runs' numbers: each claim below is a phrase of a page
with its numbers formatted from the spec's results (tests/data/results/, which tests/run/test_shipped_specs.py
holds equal to the run), or from a run made here. A changed run or an edited claim fails here."""

import json
import re

import pytest

from specs import ROOT

RESULTS = ROOT / "tests" / "data" / "results"


def written(x: float, digits: int = 1) -> str:
    """``x`` as the docs write it: 1.2e-5, −7.8e-16 (a true minus, no exponent padding), 0."""
    if x == 0.0:
        return "0"
    text = f"{x:.{digits}e}"
    text = re.sub(r"e([+-])0*(\d)", lambda m: "e" + ("-" if m[1] == "-" else "") + m[2], text)
    return text.replace("-", "−", 1) if text.startswith("-") else text


def fixed(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}f}".replace("-", "−")


def page(name: str) -> str:
    return " ".join((ROOT / "docs" / name).read_text().split())


def results(stem: str) -> dict:
    return json.loads((RESULTS / f"{stem}.json").read_text())


def _robust(stem: str) -> dict:
    return results(stem)["robustness"]


def _claims() -> list[tuple[str, str]]:
    """(page, phrase) pairs, the phrase's numbers from the results."""
    rob, mj, sp = _robust("robust"), _robust("robust_mujoco"), _robust("spatial_robust")
    c, m, s = rob["corrected"], mj["corrected"], sp["corrected"]
    sim = results("paper_mujoco")["simulation"]
    rotations = [sum(x * x for x in r) ** 0.5 for r in s["rotation_per_cycle"]]
    held = max(rotations[-s["hold_cycles"] :])
    fourier = results("paper_fourier")["loop_search"]
    no_safe = results("fourier_no_safe_ellipse")["loop_search"]
    return [
        (
            "method.md",
            f"open loop the model's loop drifts {written(rob['open_loop']['theta0_drift_per_cycle'], 2)} rad",
        ),
        (
            "method.md",
            f"holonomic after {c['cycles']} cycles ({written(c['theta0_drift_per_cycle'])} rad per cycle), the "
            f"attitude is back after {c['reoriented_cycle']}, and the {c['hold_cycles']} held cycles turn the base by "
            f"at most {written(c['hold_drift'])} rad each",
        ),
        ("method.md", f"open loop the model's loop drifts {written(mj['open_loop']['theta0_drift_per_cycle'], 2)} rad"),
        (
            "method.md",
            f"holonomic after {m['cycles']} cycles ({written(m['theta0_drift_per_cycle'])} rad per cycle), the "
            f"attitude is back after {m['reoriented_cycle']}, the {m['hold_cycles']} held cycles turn the base by at "
            f"most {written(m['hold_drift'])} rad each, and every cycle leaves the joints within "
            f"{written(m['max_joint_closure'])} rad of the start",
        ),
        (
            "method.md",
            f"ellipse I turns the base by {written(sim['initial']['theta0_change_per_cycle'][0], 6)} rad per cycle",
        ),
        (
            "method.md",
            f"selected loop by {written(sim['converged']['theta0_change_per_cycle'][0])} to "
            f"{written(min(sim['converged']['theta0_change_per_cycle']))} rad per cycle",
        ),
        ("method.md", "peak torques of {:.1f} and {:.1f} N·m".format(*sim["initial"]["peak_torque"])),
        (
            "spatial.md",
            f"holonomic after {s['cycles']} cycles ({written(rotations[s['cycles'] - 1])} rad), the attitude back "
            f"after {s['reoriented_cycle']}, held {s['hold_cycles']} cycles at {written(held)} "
            f"rad at most, the joints back within {written(s['max_joint_closure'])} rad each cycle",
        ),
        ("spatial.md", f"open loop {written(sp['open_loop']['rotation_drift_per_cycle'])} rad per cycle"),
        (
            "method.md",
            f"the clearest simple two-harmonic Fourier loop keeps {fixed(fourier['converged']['clearance'])} rad",
        ),
        ("method.md", f"the clearest simple Fourier loop keeps {fixed(no_safe['converged']['clearance'])} rad"),
    ]


@pytest.mark.parametrize("claim", range(len(_claims())))
def test_a_claim_of_the_docs_is_the_runs(claim):
    name, phrase = _claims()[claim]
    assert phrase in page(name), f"{name} does not say: {phrase}"


def test_the_mujoco_claim_at_one_second_cycles_is_what_the_run_gives():
    """paper_mujoco's selected loop at 1 s cycles (a run made here): the first cycle's turn and the later ones'."""
    from pipeline.run.experiment import build, run_stages
    from pipeline.run.spec import load_spec

    res = build(load_spec(ROOT / "experiments" / "paper_mujoco.toml").replace({"simulation.period": 1.0}))
    run_stages(res, progress=lambda _: None, only=("search", "simulation"))
    (converged,) = [r for r in res.simulation.runs if r.name == "converged"]
    turns = converged.theta0_change_per_cycle
    phrase = (
        f"At 1 s cycles the same loop turns the base by {written(turns[0])} rad in its first cycle and by "
        f"{written(turns[-1])} rad in each one after"
    )
    assert phrase in page("method.md"), phrase
