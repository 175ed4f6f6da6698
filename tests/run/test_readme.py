"""The README is a front door that holds: its Library API snippet runs as written, its two set-up
commands are the ones CI runs, and it stays short, with the long references in docs/."""

import re
import subprocess
import sys

from specs import ROOT

README = (ROOT / "README.md").read_text()


def test_the_library_api_snippet_runs_as_written(tmp_path):
    code = README.split("## Library API\n\n```python\n", 1)[1].split("```", 1)[0]
    script = tmp_path / "snippet.py"
    script.write_text(code)
    proc = subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    outcome, drift, joints = proc.stdout.split()
    assert outcome == "safe" and abs(float(drift)) < 1e-12 and float(joints) < 1e-9


def test_the_readme_is_a_front_door_with_links_that_resolve():
    assert len(README.splitlines()) <= 200
    for target in re.findall(r"\]\((docs/[^)#]+)", README):
        assert (ROOT / target).is_file(), target
    ci = (ROOT / ".ci" / "run").read_text()
    setup = re.findall(r"```\n(python3\.11 -m venv .*)\n```", README)
    assert len(setup) == 2 and setup[1] in ci  # the main job, and the suite exactly as CI runs it


def test_the_docs_name_modules_and_objects_that_exist():
    """Every module path (`pipeline/…py`) and dotted name (`pipeline.…`) the README and docs/ give is there."""
    import importlib

    missing = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = page.read_text()
        paths = re.findall(r"`(pipeline/[\w/]+\.py)`", text)
        missing += [f"{page.name}: {p}" for p in paths if not (ROOT / p).is_file()]
        for dotted in set(re.findall(r"`~?(pipeline\.[a-z_]\w*(?:\.\w+)*)", text)):
            parts = dotted.split(".")
            for cut in range(len(parts), 0, -1):
                try:
                    found = importlib.import_module(".".join(parts[:cut]))
                    break
                except ImportError:
                    continue
            try:
                for name in parts[cut:]:
                    found = getattr(found, name)
            except AttributeError:
                missing.append(f"{page.name}: {dotted}")
    assert not missing, missing


def _table_rows() -> dict[str, str]:
    """The README's table of the note's numbers: its first column → its last."""
    rows = {}
    for line in README.split("| | the note | this pipeline |", 1)[1].split("\n\n", 1)[0].splitlines()[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        rows[cells[0]] = cells[-1]
    return rows


def _phi(value: float) -> str:
    return f"{value:.5f}".replace("-", "−")


def test_the_readme_table_holds_the_numbers_of_the_paper_run():
    """Each number of the README's table, from the results of experiments/paper.toml (its reference, which
    tests/run/test_shipped_specs.py holds equal to the run): a changed run or an edited claim fails here."""
    import json

    res = json.loads((ROOT / "tests" / "data" / "results" / "paper.json").read_text())
    search, sim, tracking = res["loop_search"], res["simulation"], res["tracking"]
    rows = _table_rows()

    def cell(start: str) -> str:
        return next(v for k, v in rows.items() if k.startswith(start))

    zeta_i = search["initial"]["zeta"]
    assert f"{zeta_i * 1e3:.4f} × 10⁻³ rad" in cell("ζ of ellipse I")
    mantissa, exponent = f"{search['reference']['zeta']:.1e}".split("e-")
    assert f"{mantissa} × 10⁻¹⁰ rad" in cell("ζ of the note's ellipse II") and int(exponent) == 10
    first, other = search["first"], search["alternative"]
    for word, r in (("Newton", first), ("steepest descent", other)):
        c = r["converged"]
        assert r["success"] and f"{word} a = {c['a']:.5f}, b = {c['b']:.5f}, φ = {_phi(c['phi'])}" in cell("search")
    assert f"({first['zeta_evaluations']} ζ evaluations, clearance {first['check']['clearance']:.3f} rad)" in cell(
        "search"
    )
    assert f"({other['zeta_evaluations']}, {other['check']['clearance']:.3f} rad)" in cell("search")
    curve = search["curve"]
    best = max(curve["points"], key=lambda p: p["clearance"])
    whole = cell("the whole ζ = 0 set")
    assert f"{curve['branches']} branches, {len(curve['points'])} loops" in whole
    assert f"clearance up to {best['clearance']:.3f} rad at a ≈ {best['a']:.2f}" in whole
    chosen = search["converged"]
    assert search["outcome"] == "safe" and (
        f"a = {chosen['a']:.5f}, b = {chosen['b']:.5f}, φ = {_phi(chosen['phi'])}, clearance "
        f"{chosen['clearance']:.3f} rad: outcome `safe`" in cell("selected loop (")
    )
    assert f"(clearance {search['reference']['check']['clearance']:.3f} rad)" in next(
        k for k in README.splitlines() if k.startswith("| selected loop (")
    )
    initial, converged = sim["initial"], sim["converged"]
    path_i = cell("path I")
    assert f"Δθ0 = {initial['theta0_drift_per_cycle'] * 1e3:.4f}e-3 rad per cycle" in path_i
    assert "(= ζ to 1e-16)" in path_i and abs(initial["theta0_drift_per_cycle"] - zeta_i) <= 1e-16
    assert f"x_E drifts {initial['ee_drift_per_cycle'] * 1e3:.1f} mm per cycle" in path_i
    assert "below 1e-16 rad and 1e-14 m per cycle" in cell("selected loop, 20")
    assert abs(converged["theta0_drift_per_cycle"]) < 1e-16 and converged["ee_drift_per_cycle"] < 1e-14
    drift, error = max(abs(x) for x in tracking["joint_drift"]), tracking["max_tracking_error"]
    assert f"\\|Δθ_i\\| ≤ {drift:.1e} rad, error {error:.1e} m" in cell("tracking C_W")
