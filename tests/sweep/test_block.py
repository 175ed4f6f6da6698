"""An atlas block (its starts searched together, :mod:`pipeline.sweep.block`) gives the rows of its
tasks run one by one (:func:`pipeline.sweep.task.task_row`): every key, every value, the messages
with the numbers in them."""

import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.run.spec import load_spec
from pipeline.sweep.batch import run_batch
from pipeline.sweep.block import block_rows, blockable
from pipeline.sweep.task import task_row

from shapes import random_ellipses

ROOT = Path(__file__).resolve().parents[2]
ATLAS = ROOT / "experiments" / "atlas.toml"


def _starts(spec, count, seed, n=2):
    rng = np.random.default_rng(seed)
    base = list(spec.theta)
    out = []
    for _ in range(count):
        theta = list(base)
        for joint in spec.plane:
            theta[joint] = float(rng.uniform(-np.pi, np.pi))
        out.append(spec.replace({"start.theta": theta}))
    return out


def test_a_block_gives_the_rows_of_its_tasks_one_by_one():
    spec = load_spec(ATLAS)
    specs = [spec, *_starts(spec, 47, seed=11)]
    one = [task_row(s, ["search"]) for s in specs]
    assert block_rows(specs, ["search"]) == one
    outcomes = {row["loop_search.outcome"] for row in one}
    assert {"safe", "singular", "no_root"} <= outcomes  # the block holds every kind of answer
    assert any(row["loop_search.first.success"] for row in one) and not all(
        row["loop_search.first.success"] for row in one
    )


@pytest.mark.parametrize(
    "changes", [{"search.target_zeta": 0.01}, {"search.select": "safest"}, {"search.select": "first"}]
)
def test_other_targets_and_selections(changes):
    spec = load_spec(ATLAS).replace(changes)
    specs = _starts(spec, 12, seed=5)
    assert block_rows(specs, ["search"]) == [task_row(s, ["search"]) for s in specs]


def test_a_plane_of_a_tree():
    """The dual arm's loop plane (one joint of each arm), its other joints held, two end effectors."""
    spec = load_spec(ROOT / "experiments" / "dual_arm.toml").replace(
        {"search.trace": "scan", "search.compare": False, "search.max_iterations": 12}
    )
    specs = _starts(spec, 6, seed=2)
    assert all(blockable(s, ["search"]) for s in specs)
    assert block_rows(specs, ["search"]) == [task_row(s, ["search"]) for s in specs]


def test_run_batch_blocks_an_atlas_and_says_the_same():
    spec = load_spec(ATLAS)
    toml = ATLAS.read_text().split("[sweep]")[0].replace("../robots/", str(ROOT / "robots") + "/")
    tasks = [(k, {"start.theta": [float(a), float(b)]}) for k, (a, b) in enumerate(np.linspace([-3, -3], [3, 2.5], 9))]
    blocked = run_batch(toml, str(ATLAS), tasks, ["search"])
    alone = run_batch(toml, str(ATLAS), tasks, ["search"], blocks=False)
    assert blocked.rows == alone.rows
    assert [row["task"] for row in blocked.rows] == list(range(9))
    assert json.dumps(blocked.rows) == json.dumps(alone.rows)
    assert spec.search.trace == "scan"


@pytest.mark.parametrize(
    "changes",
    [
        {"search.compare": True},
        {"search.method": "steepest-descent"},
        {"search.trace": "follow"},
        {"search.select": "optimal"},
    ],
)
def test_what_a_block_cannot_run_runs_task_by_task(changes):
    spec = load_spec(ATLAS).replace(changes)
    assert not blockable(spec, ["search"])
    assert block_rows([spec], ["search"]) is None
    assert not blockable(load_spec(ATLAS), ["search", "simulation"])


@pytest.mark.parametrize("quantity", ["curvature", "margin"])
def test_a_plane_table_keeps_within_its_bound(paper_arm, quantity):
    """Bilinear on the torus: within its stated bound of the model at points it was not checked at,
    and the bound is the size of the interpolation error (the rule h²/8 |f''|), not a blanket."""
    from pipeline.model.singularity import singularity_margin
    from pipeline.plane_tables.table import PlaneTable

    def exact(points):
        if quantity == "margin":
            return singularity_margin(paper_arm.generalized_jacobian(points))
        return paper_arm.curvature_matrix(points)[..., 0, 1]

    table = PlaneTable(paper_arm, (0.0, 0.0), (0, 1), quantity, size=128)
    points = np.random.default_rng(42).uniform(-20, 20, (20000, 2))  # far outside one period too
    error = np.abs(table(points) - exact(points)).max()
    assert 0 < error <= table.bound < 20 * error
    fine = PlaneTable(paper_arm, (0.0, 0.0), (0, 1), quantity, size=256)
    assert fine.bound == pytest.approx(table.bound / 4, rel=0.3)  # second order in h


@pytest.mark.parametrize(
    "urdf, tools, plane, start",
    [
        ("paper_2link.urdf", None, (0, 1), (0.0, 0.0)),
        ("dual_arm.urdf", ["right_tool", "left_tool"], (0, 2), (0.0, 0.3, 0.0, -0.5)),
    ],
)
def test_the_spectral_scan_has_the_model_scan_signs_and_extremes(urdf, tools, plane, start):
    """A block's scans from the plane's spectrum: the signs, lowest and highest ζ of each start's scan
    are those of the model's scan, and the values close to them, for starts of every kind of answer."""
    from pipeline.loops.ellipse import EllipseLoop
    from pipeline.loops.ellipse_set import ZetaSet, _Block
    from pipeline.model.planar import PlanarArm
    from pipeline.plane_tables.spectrum import PlaneSpectrum
    from pipeline.settings import SearchSettings

    arm = PlanarArm(ROOT / "robots" / urdf) if tools is None else PlanarArm(ROOT / "robots" / urdf, tools)
    spectrum = PlaneSpectrum(arm, start, plane)
    rng = np.random.default_rng(5)
    initials = []
    for s in [(1.75, -0.15), (0.3, 2.9), (-2.0, -1.0), *rng.uniform(-np.pi, np.pi, (13, 2))]:
        at = list(start)
        at[plane[0]], at[plane[1]] = s
        initials.append(EllipseLoop(tuple(at), plane, 0.4, 0.25, 0.2))
    sets = [ZetaSet(arm, initial, SearchSettings()) for initial in initials]
    crossing = 0
    for zset, (_, _, spectral) in zip(sets, _Block(arm, sets).scans(spectrum)):
        _, _, exact = zset.scan()
        assert np.array_equal(np.sign(exact), np.sign(spectral))
        assert (exact.min(), exact.max()) == (spectral.min(), spectral.max())
        assert np.abs(exact - spectral).max() < 1e-6
        crossing += exact.min() < 0 < exact.max()
    assert 3 <= crossing < len(sets)  # scans that cross ζ = 0 and scans that do not
    # a target a hair (1e-11 rad, below the spectrum's error) from one scan loop's ζ: its sign is the model's
    _, _, first = sets[0].scan()
    for value in first.ravel()[::97]:
        settings = SearchSettings(target_zeta=float(value) + 1e-11)
        near = [ZetaSet(arm, initial, settings) for initial in initials[:2]]
        for zset, (_, _, spectral) in zip(near, _Block(arm, near).scans(spectrum)):
            _, _, exact = zset.scan()
            assert np.array_equal(np.sign(exact - zset.target), np.sign(spectral - zset.target))


@pytest.mark.parametrize(
    "urdf, tools, plane, start",
    [
        ("paper_2link.urdf", None, (0, 1), (0.0, 0.0)),
        ("dual_arm.urdf", ["right_tool", "left_tool"], (0, 2), (0.0, 0.3, 0.0, -0.5)),
    ],
)
def test_the_plane_tables_change_no_check(urdf, tools, plane, start):
    """check_loops with the plane's tables (F's signs from its table, the pruned clearances) gives the
    checks of the model alone, on loops that enclose F = 0 and loops that do not."""
    from pipeline.model.planar import PlanarArm
    from pipeline.plane_tables import shared_tables
    from pipeline.stages.search import check_loops

    arm = PlanarArm(ROOT / "robots" / urdf) if tools is None else PlanarArm(ROOT / "robots" / urdf, tools)
    loops = random_ellipses(start, plane, 120, seed=8, largest_log_axis=0.5)
    tables = shared_tables(arm, [loop.start for loop in loops], plane)
    assert tables is not None
    alone, tabled = check_loops(arm, loops), check_loops(arm, loops, tables)
    assert tabled == alone
    encloses = [c.encloses_curvature_zero for c in alone]
    assert 10 < sum(encloses) < len(encloses) - 10  # both kinds of loop


def test_loops_that_just_enclose_f_zero_or_just_miss_it_get_the_models_answer(paper_arm):
    """Loops shrunk about their start (bisection on the scale of both axes) until their interior just
    stops meeting F = 0, then just inside and just outside that scale: the tabled test, which decides
    yes and no where F's table is beyond its bound, gives the model's answer on every one."""
    from pipeline.loops import EllipseLoop
    from pipeline.loops.zeta import encloses_curvature_zero
    from pipeline.plane_tables import shared_tables

    loops = random_ellipses((0.0, 0.0), (0, 1), 120, seed=21, largest_log_axis=0.5)
    tables = shared_tables(paper_arm, [loop.start for loop in loops], (0, 1))

    def shrunk(loop, scale):
        return EllipseLoop(loop.start, loop.plane, loop.a * scale, loop.b * scale, loop.phi)

    def encloses(loop):
        return encloses_curvature_zero(paper_arm, [loop])[0]

    edge = []
    for loop in [loop for loop, yes in zip(loops, encloses_curvature_zero(paper_arm, loops)) if yes][:20]:
        low, high = 0.0, 1.0
        if encloses(shrunk(loop, 1e-3)):
            continue  # a start where F = 0
        for _ in range(30):
            mid = 0.5 * (low + high)
            low, high = (low, mid) if encloses(shrunk(loop, mid)) else (mid, high)
        edge += [shrunk(loop, low), shrunk(loop, high)]
    assert len(edge) >= 20
    alone = encloses_curvature_zero(paper_arm, edge)
    assert 5 < sum(alone) < len(edge) - 5
    assert encloses_curvature_zero(paper_arm, edge, tables) == alone
