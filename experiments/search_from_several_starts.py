"""Loop search from several start configurations, each recorded as its own run.

    python experiments/search_from_several_starts.py [--rerun off]

Uses the pipeline as a library: load the paper's spec, change its start configuration, run
the stages and record them (one run directory per start under logs/), then compare.
"""

import argparse
from pathlib import Path

from pipeline.run.runner import run_spec
from pipeline.run.spec import load_spec

STARTS = [(1.75, -0.15), (1.8, -0.2), (1.9, -0.1)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rerun", default="off", choices=("save", "off"), help="write run.rrd too (default off)")
    args = parser.parse_args()
    base = load_spec(Path(__file__).with_name("paper.toml"))
    rows = []
    for theta in STARTS:
        spec = base.replace(
            {
                "experiment.name": f"paper_start_{theta[0]}_{theta[1]}",
                "start.theta": theta,
                "simulation.cycles": 5,
                "tracking.cycles": 3,
            }
        )
        outcome = run_spec(spec, rerun=args.rerun)
        s = outcome.results.get("loop_search", {})
        rows.append((theta, outcome.status, s.get("converged"), outcome.run_dir))
    print("\nstart θ            status     converged (a, b, φ, ζ)")
    for theta, status, c, run_dir in rows:
        conv = "—" if not c else f"{c['a']:.5f}, {c['b']:.5f}, {c['phi']:.5f}, {c['zeta']:.1e}"
        print(f"{theta!s:<18} {status:<10} {conv}   {run_dir}")
    return 0 if all(r[1] == "complete" for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
