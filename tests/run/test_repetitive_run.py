"""A three-link run under the repetitive law, end to end: the comparison, the correction, and what the records say."""

import json

import numpy as np

from pipeline.cli import main

from specs import ROOT, read_mcap

SPEC = """
[experiment]
name = "three_link_repetitive_short"
[robot]
urdf = "{urdf}"
[start]
theta = [2.0, -0.5, 0.6]
[loop]
a = 0.3
b = 0.2
phi = 0.3
plane = [1, 2]
[maps]
grid = 24
[search]
compare = false
[simulation]
cycles = 2
samples_per_cycle = 20
[tracking]
cycles = 8
samples_per_cycle = 20
law = "repetitive"
start_offset = [0.0, 0.0, 0.05]
"""


def test_a_repetitive_run_records_the_comparison_and_the_correction(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(urdf=ROOT / "robots" / "three_link.urdf"))
    out = tmp_path / "run"
    assert main(["run", str(spec), "--out", str(out), "--rerun", "off"]) == 0
    trk = json.loads((out / "results.json").read_text())["tracking"]
    assert trk["law"] == "repetitive" and trk["pseudoinverse"]["law"] == "pseudoinverse"
    assert trk["start"][2] == 0.65  # the moved joint keeps its offset; joints 1–2 put x_E back on C_W
    c = trk["correction"]
    assert c["repeat_cycle"] is not None and c["repeat_cycle"] <= 8
    k = c["repeat_cycle"] - 1  # the cycle that repeated, against the pseudoinverse's same cycle
    assert abs(c["theta0_change"][k]) <= 1e-10 <= 1e-4 * abs(trk["pseudoinverse"]["theta0_change_per_cycle"][k])
    np.testing.assert_allclose(c["theta0_change"], trk["theta0_change_per_cycle"], rtol=0, atol=1e-15)
    report = (out / "report.md").read_text()
    assert f"after {c['repeat_cycle']} cycles" in report and "| C_W, for comparison | pseudoinverse |" in report
    assert "negligible, as the note says" not in report
    assert (out / "figures" / "tracking_repetitive.png").stat().st_size > 10_000
    counts, _, (messages, _) = read_mcap(out / "run.mcap")
    assert counts["/tracking/C_W_pseudoinverse/state"] > 0
    assert any("tracking C_W (repetitive): repeats" in m.message for m in messages["/events"])
