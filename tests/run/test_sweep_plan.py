"""The [sweep] section: validated before any work, expanded to the product of its tables."""

import subprocess
import sys

import numpy as np
import pytest

from pipeline.errors import SpecError
from pipeline.run import sweep_plan
from pipeline.run.experiment import STAGES
from pipeline.run.spec import load_spec

from specs import ROOT, SHORT, SWEEP, write_spec


def sweep_spec(tmp_path, section: str):
    return load_spec(write_spec(tmp_path, SHORT + "\n" + section))


def test_tasks_are_the_product_of_the_tables_first_slowest(tmp_path):
    spec = sweep_spec(
        tmp_path,
        """
[sweep]
stages = ["search", "simulation"]
[[sweep.vary]]
key = "loop.a"
values = [0.3, 0.4]
[[sweep.vary]]
key = "start.theta"
range = [[1.0, 2.0, 3], [0.0, 0.0, 1]]
""",
    )
    plan = spec.sweep
    assert plan.count == 6 and plan.stages == ("search", "simulation")
    tasks = list(plan.tasks())
    assert tasks[0][1] == {"loop.a": 0.3, "start.theta": (1.0, 0.0)}
    assert tasks[4][1] == {"loop.a": 0.4, "start.theta": (1.5, 0.0)}
    assert plan.columns(4) == {"loop.a": 0.4, "start.theta.0": 1.5, "start.theta.1": 0.0}
    assert plan.column_names == ["loop.a", "start.theta.0", "start.theta.1"]
    index, task = spec.tasks()[5]
    assert index == 5 and task.theta == (2.0, 0.0) and task.family_table.a == 0.4 and task.sweep is None


def test_endpoint_false_leaves_out_the_periodic_end(tmp_path):
    spec = load_spec(write_spec(tmp_path, SWEEP))
    axes = spec.sweep.varies[0].axes
    np.testing.assert_allclose(axes[0], -np.pi + 2 * np.pi * np.arange(4) / 4)
    np.testing.assert_allclose(axes[1], np.linspace(-1, 1, 5, endpoint=False))
    assert spec.sweep.count == 20


def test_samples_are_drawn_from_their_seed_and_keys_can_move_together(tmp_path):
    section = """
[plant]
mass = 0.01
[sweep]
[[sweep.vary]]
key = ["plant.mass", "plant.izz"]
values = [0.01, 0.05]
[[sweep.vary]]
key = "plant.seed"
samples = {{ count = 4, low = 0, high = 1000, seed = 9 }}
"""
    a, b = sweep_spec(tmp_path, section), sweep_spec(tmp_path, section)
    seeds = [t[1]["plant.seed"] for t in a.sweep.tasks()][:4]
    assert seeds == [t[1]["plant.seed"] for t in b.sweep.tasks()][:4]
    assert all(isinstance(s, int) and 0 <= s < 1000 for s in seeds)
    expected = np.floor(np.random.default_rng(9).uniform(0, 1000, 4)).astype(int).tolist()
    assert seeds == expected
    _, task = a.tasks()[5]
    assert task.plant.mass == task.plant.izz == 0.05


@pytest.mark.parametrize(
    "section, message",
    [
        ("[sweep]\nstages = ['search']", "at least one [[sweep.vary]]"),
        ("[sweep]\nstages = ['fly']\n[[sweep.vary]]\nkey = 'loop.a'\nvalues = [0.3]", "unknown stage 'fly'"),
        ("[sweep]\nstages = ['tracking']\n[[sweep.vary]]\nkey = 'loop.a'\nvalues = [0.3]", "needs 'search'"),
        ("[sweep]\n[[sweep.vary]]\nkey = 'loop.colour'\nvalues = [0.3]", "not a numeric spec key"),
        ("[sweep]\n[[sweep.vary]]\nkey = 'experiment.name'\nvalues = ['x']", "not a numeric spec key"),
        ("[sweep]\n[[sweep.vary]]\nkey = 'loop.a'\nvalues = [0.3]\nrange = [0, 1, 2]", "exactly one of"),
        ("[sweep]\n[[sweep.vary]]\nkey = 'loop.a'\nrange = [0.1, 0.2]", "[start, stop, count]"),
        ("[sweep]\n[[sweep.vary]]\nkey = 'loop.a'\nvalues = [nan]", "finite"),
        ("[sweep]\n[[sweep.vary]]\nkey = 'loop.a'\nrange = [0.1, 0.2, 2000000]", "at most"),
        (
            "[sweep]\n[[sweep.vary]]\nkey = 'start.theta'\nrange = [[0, 1, 1000], [0, 1, 1001]]",
            "1001000 values; at most",
        ),
        ("[sweep]\n[[sweep.vary]]\nkey = 'plant.seed'\nvalues = [1.5]", "not an integer"),
        (  # 10^6 draws of 10^4 numbers: 80 GB before a task ran
            "[sweep]\n[[sweep.vary]]\nkey = 'start.theta'\n"
            "samples = {{ count = 1000000, low = [0.0, 0.0], high = [1.0, 1.0], seed = 1 }}".replace(
                "[0.0, 0.0]", "[" + ", ".join(["0.0"] * 10000) + "]"
            ).replace("[1.0, 1.0]", "[" + ", ".join(["1.0"] * 10000) + "]"),
            "1000000 draws of 10000 numbers are 10000000000 numbers; at most 10000000",
        ),
        (
            "[sweep]\n[[sweep.vary]]\nkey = 'loop.a'\nvalues = [0.3]\n[[sweep.vary]]\nkey = 'loop.a'\nvalues = [1]",
            "two tables",
        ),
        (
            "[sweep]\n[[sweep.vary]]\nkey = 'loop.a'\nvalues = [0.3, -1.0]",
            "spec.toml: sweep task 1 (loop.a = -1.0): loop.a must be >= 0.001",
        ),
        ("[sweep]\n[[sweep.vary]]\nkey = 'start.base'\nvalues = [[1.0, 2.0]]", "start.base takes 3 values"),
        ("[sweep]\nspeed = 3\n[[sweep.vary]]\nkey = 'loop.a'\nvalues = [0.3]", "unknown key sweep.speed"),
    ],
)
def test_bad_sweep_sections_name_the_problem(tmp_path, section, message):
    with pytest.raises(SpecError, match=message.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        sweep_spec(tmp_path, section)


def test_the_sweep_names_the_stages_the_runner_has():
    assert tuple(stage.short for stage in STAGES) == sweep_plan.STAGES


def test_a_sweep_task_outside_the_joint_limits_stops_before_any_directory(tmp_path):
    spec = write_spec(
        tmp_path, SHORT + "\n[sweep]\n[[sweep.vary]]\nkey = 'start.theta'\nvalues = [[1.0, 0.0], [9.0, 0.0]]"
    )
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "pipeline", "sweep", str(spec), "--out", str(out)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "sweep task 1" in proc.stderr and "outside joint" in proc.stderr
    assert not out.exists()


def test_the_monte_carlo_rows_scale_with_the_parameter_error(tmp_path):
    """Each plant's perturbation is the same draw scaled by the error level, so to first order the
    open-loop drift ζ_plant of the model's holonomic loop (ζ_model = 0) is linear in it: 2 % drifts twice 1 %."""
    from pipeline.run.spec import load_spec as load
    from pipeline.sweep.batch import run_batch

    text = (ROOT / "experiments" / "robust_montecarlo.toml").read_text()
    text = text.replace('"../robots/', f'"{ROOT / "robots"}/').replace("[0.01, 0.05, 0.1]", "[0.01, 0.02]")
    text = text.replace("range = [1, 20, 20]", "range = [3, 4, 2]")
    path = tmp_path / "mc.toml"
    path.write_text(text)
    spec = load(path)
    assert spec.sweep.count == 4
    rows = run_batch(spec.replace({}).as_run(), str(spec.path), list(spec.sweep.tasks()), spec.sweep.stages).rows
    drift = [r["robustness.open_loop.theta0_drift_per_cycle"] for r in rows]
    assert all(r["status"] == "complete" for r in rows)
    for seed in (0, 1):  # tasks: (1 %, seed 3), (1 %, seed 4), (2 %, seed 3), (2 %, seed 4)
        assert drift[2 + seed] / drift[seed] == pytest.approx(2.0, rel=0.05)
    assert all(abs(r["robustness.corrected.theta0_drift_per_cycle"]) <= 1e-10 for r in rows)


def test_an_atlas_is_a_grid_of_starts_and_nothing_else(tmp_path):
    from pipeline.sweep.atlas import atlas_vary

    spec = load_spec(write_spec(tmp_path, SWEEP))
    assert atlas_vary(spec.sweep, spec.plane) is not None
    more = load_spec(write_spec(tmp_path, SWEEP + "[[sweep.vary]]\nkey = 'loop.a'\nvalues = [0.3, 0.4]\n", "more.toml"))
    assert atlas_vary(more.sweep, more.plane) is None  # two areas would share a cell
    line = load_spec(write_spec(tmp_path, SWEEP.replace("[-1.0, 1.0, 5]", "[-0.15, -0.15, 1]"), "line.toml"))
    assert atlas_vary(line.sweep, line.plane) is None  # a line of starts is not a map of the plane
