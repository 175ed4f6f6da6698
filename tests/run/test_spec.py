"""Specs: every table validated by one walker before any work, errors named as section.key."""

import copy
import re
import subprocess
import sys

import pytest

from pipeline.cli import main
from pipeline.errors import SpecError
from pipeline.loops import EllipseLoop, FourierLoop
from pipeline.run.spec import load_spec, parse_spec
from pipeline.settings import SearchSettings, TrackingSettings

from specs import ROOT, SHORT, write_spec

FOURIER = SHORT.replace(
    "a = 0.4\nb = 0.25\nphi = 0.2",
    'family = "fourier"\nharmonics = 2\ncos = [[0.39, 0.0], [0.079, 0.0]]\nsin = [[-0.05, 0.0], [0.245, 0.0]]',
)


def test_the_paper_spec_is_valid():
    spec = load_spec(ROOT / "experiments" / "paper.toml")
    loop = spec.initial_loop()
    assert (
        isinstance(loop, EllipseLoop) and spec.theta == (1.75, -0.15) and (loop.a, loop.b, loop.phi) == (0.4, 0.25, 0.2)
    )
    assert spec.simulation.cycles == 20 and spec.tracking.cycles == 10 and spec.search.tolerance == 1e-10
    assert spec.urdf == (ROOT / "robots" / "paper_2link.urdf").resolve()


def test_defaults_come_from_the_settings_tables(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    assert spec.search == SearchSettings()
    assert spec.tracking == TrackingSettings(cycles=2, samples_per_cycle=20, circle_center=(0.0, -0.05))


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "experiments").glob("*.toml")))
def test_every_shipped_spec_is_valid(name):
    load_spec(ROOT / "experiments" / name)


def test_a_fourier_spec_gives_a_fourier_loop(tmp_path):
    loop = load_spec(write_spec(tmp_path, FOURIER)).initial_loop()
    assert isinstance(loop, FourierLoop) and loop.harmonics == 2 and loop.cos[1] == (0.079, 0.0)


@pytest.mark.parametrize(
    "text, old, new, message",
    [
        (SHORT, "a = 0.4", "a = 0.4\nc = 1", "unknown key loop.c"),
        (SHORT, "a = 0.4", "a = -0.4", "loop.a must be >= 0.001"),
        (SHORT, "a = 0.4", 'a = "wide"', "loop.a must be a number"),
        (SHORT, "a = 0.4\n", "", "missing required key loop.a"),
        (SHORT, "a = 0.4", "a = nan", "loop.a must be a finite number"),
        (SHORT, "phi = 0.2", "phi = -inf", "loop.phi must be a finite number"),
        (SHORT, "cycles = 2\nsamples", "cycles = 0\nsamples", "simulation.cycles must be >= 1"),
        (
            SHORT,
            "cycles = 2\nsamples_per_cycle = 20\ncircle",
            "cycles = 1.5\nsamples_per_cycle = 20\ncircle",
            "tracking.cycles must be an integer",
        ),
        (SHORT, "[maps]", "[mapz]", "unknown section [mapz]"),
        (SHORT, "grid = 24", 'grid = 24\nmethod = "newton"', "unknown key maps.method"),
        (SHORT, "grid = 24", "grid = 3000", "maps.grid must be <= 1024"),
        (SHORT, "[maps]", "[search]\ntolerance = 1e-320\n[maps]", "search.tolerance must be >= 1e-16"),
        (
            SHORT + '[plant]\nengine = "mujoco"\n',
            "cycles = 2\nsamples",
            "period = 100.0\ncycles = 2\nsamples",
            "= 8080000 MuJoCo steps on the plant; at most 2000000",
        ),
        (SHORT, "cycles = 2\nsamples", "period = 1e-300\ncycles = 2\nsamples", "simulation.period must be >= 1e-06"),
        (SHORT, "theta = [1.75, -0.15]", "theta = [nan, -0.15]", "start.theta[0] must be a finite number"),
        (SHORT, "a = 0.4", 'family = "spline"\na = 0.4', "loop.family must be one of ellipse, fourier"),
        (
            SHORT,
            "[reference]\nzeta_initial = 1.621e-3\na = 0.49696",
            "[reference]\nzeta_initial = 1.621e-3",
            "reference.a, reference.b and reference.phi go together",
        ),
        (FOURIER, "harmonics = 2", "harmonics = 3", "loop.cos[0] must have harmonics = 3 values"),
        (FOURIER, "sin = [[-0.05, 0.0], [0.245, 0.0]]", "", "missing required key loop.sin"),
        (FOURIER, "sin = [[-0.05, 0.0], [0.245, 0.0]]", "sin = [[0.0, 0.0], [0.0, 0.0]]", "enclose an area of 0 rad²"),
        (FOURIER, "harmonics = 2", "harmonics = 2\na = 0.3", "unknown key loop.a"),
    ],
)
def test_bad_specs_name_the_key(tmp_path, text, old, new, message):
    assert old in text
    path = write_spec(tmp_path, text.replace(old, new, 1))
    with pytest.raises(SpecError, match=re.escape(message)):
        load_spec(path)


def test_a_spec_that_is_not_utf8_is_refused(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_bytes(SHORT.encode("utf-16"))
    with pytest.raises(SpecError, match="not a UTF-8 text file"):
        load_spec(path)


def test_replaced_keys_are_validated_again(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    moved = spec.replace({"start.theta": (1.8, -0.2), "simulation.cycles": 5})
    assert moved.theta == (1.8, -0.2) and moved.simulation.cycles == 5 and spec.simulation.cycles == 2
    with pytest.raises(SpecError, match=re.escape("simulation.cycles must be >= 1")):
        spec.replace({"simulation.cycles": 0})


def _parsed_whole(spec, values):
    """The spec of ``values`` written into a copy of the document and parsed from the start."""
    data = copy.deepcopy(spec.data)
    data.pop("sweep", None)
    for dotted, value in values.items():
        section, _, name = dotted.partition(".")
        data.setdefault(section, {})[name] = list(value) if isinstance(value, tuple) else value
    return parse_spec(data, spec.path)


REPLACEMENTS = [
    {"start.theta": (0.3, -0.4)},
    {"loop.a": 0.3, "loop.b": 0.2},
    {"loop.a": -1.0},
    {"loop.family": "circle"},
    {"loop.plane": [1, 1]},
    {"loop.plane": [1, 3]},
    {"simulation.cycles": 5, "simulation.samples_per_cycle": 10**6},
    {"plant.mass": 0.1},
    {"plant.mass": 0.1, "plant.urdf": "arm.urdf"},
    {"plant.joint_damping": 0.2},
    {"tracking.end_effector": "nowhere"},
    {"search.aspect": [2.0, 1.0]},
    {"reference.a": 0.3},
    {"bogus.key": 1},
    {"start.theta": (0.1,), "loop.phi": 0.5},
]


@pytest.mark.parametrize("name", ["paper", "atlas", "paper_fourier", "three_link_repetitive", "dual_arm", "robust"])
def test_a_replaced_spec_is_the_spec_of_the_changed_document(name):
    """Spec.replace parses again only the sections it changes; the spec, or the message, is that of the
    changed document parsed whole."""
    spec = load_spec(ROOT / "experiments" / f"{name}.toml")
    document = copy.deepcopy(spec.data)
    cases = list(REPLACEMENTS)  # (a start of two angles is also a wrong one for the larger arms)
    if spec.sweep is not None:
        cases += [values for _, values in spec.sweep.tasks()][:20]
    for values in cases:
        try:
            got, message = spec.replace(values), None
        except SpecError as exc:
            got, message = None, str(exc)
        try:
            want, expected = _parsed_whole(spec, values), None
        except SpecError as exc:
            want, expected = None, str(exc)
        assert message == expected, values
        assert got == want, values
        if got is not None:
            assert got.as_run() == want.as_run() and got.urdf == want.urdf
    assert spec.data == document  # the document replaced from is as it was


def test_the_spec_as_run_loads_to_the_same_spec(tmp_path):
    spec = load_spec(write_spec(tmp_path, FOURIER))
    again = tmp_path / "again" / "spec.toml"
    again.parent.mkdir()
    again.write_text(spec.as_run())
    reloaded = load_spec(again)
    assert reloaded.initial_loop() == spec.initial_loop() and reloaded.urdf == spec.urdf
    assert reloaded.search == spec.search and reloaded.tracking == spec.tracking


def test_validating_a_spec_does_not_import_pinocchio():
    code = (
        "import sys; from pipeline.run.spec import load_spec; load_spec(sys.argv[1]); "
        "print('pinocchio' in sys.modules, 'pipeline.stages.search' in sys.modules)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, str(ROOT / "experiments" / "paper_fourier.toml")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "False"]


def test_theta_of_the_wrong_length_stops_before_any_work(tmp_path, capsys):
    path = write_spec(tmp_path, SHORT.replace("[1.75, -0.15]", "[1.75, -0.15, 0.3]"))
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--rerun", "off"]) == 2
    assert "start.theta has 3 values but the arm paper_2link.urdf has 2 joints" in capsys.readouterr().err
    assert not out.exists()


def test_keys_lists_every_section_with_its_defaults(capsys):
    assert main(["keys"]) == 0
    out = capsys.readouterr().out
    for line in (
        "search.tolerance = 1e-10",
        "maps.grid = 121",
        "tracking.period = 1.0",
        "loop.harmonics = (required)",
        "loop.family = 'ellipse'",
    ):
        assert line in out, line
    # the bounds on a spec's work, the numbers the checks refuse beyond
    from pipeline.model.urdf import MAX_LINKS
    from pipeline.run.spec import MAX_MUJOCO_STEPS, MAX_SAMPLES
    from pipeline.run.sweep_plan import MAX_SAMPLED_NUMBERS, MAX_TASKS

    for bound in (MAX_LINKS, MAX_SAMPLES, MAX_MUJOCO_STEPS, MAX_TASKS, MAX_SAMPLED_NUMBERS):
        assert f" {bound} " in out, bound


def test_a_start_offset_of_the_wrong_length_stops_before_any_work(tmp_path, capsys):
    path = write_spec(tmp_path, SHORT.replace("circle_center = [0.0, -0.05]", "start_offset = [0.0, 0.0, 0.05]"))
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--rerun", "off"]) == 2
    assert "tracking.start_offset has 3 values but the arm paper_2link.urdf has 2 joints" in capsys.readouterr().err
    assert not out.exists()
