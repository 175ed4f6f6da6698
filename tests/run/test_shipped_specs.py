"""Every shipped spec gives the numbers it gave when its reference was written (tests/data/results/).

A regression guard, not a derivation: a change of behaviour anywhere in the stages shows up here as
the key whose number moved. Structure, strings, integers and booleans must be equal; floats equal
to 1e-9 relative (absolute 1e-15 for rounding-level values such as a holonomic loop's Δθ0), which
is far below any physical change and above a library's last-bit differences.
"""

import json
import math
from pathlib import Path

import pytest

from pipeline.run.experiment import build, run_stages
from pipeline.run.spec import load_spec

from specs import ROOT

REFERENCE = ROOT / "tests" / "data" / "results"
SPECS = sorted(p for p in (ROOT / "experiments").glob("*.toml") if load_spec(p).sweep is None)


def differences(reference, value, where=""):
    """Every place where ``value`` is not ``reference``, as 'key: reference vs value'."""
    if isinstance(reference, dict) and isinstance(value, dict):
        out = [f"{where}.{k}: missing" for k in reference if k not in value]
        out += [f"{where}.{k}: new" for k in value if k not in reference]
        for k in reference.keys() & value.keys():
            out += differences(reference[k], value[k], f"{where}.{k}")
        return out
    if isinstance(reference, list) and isinstance(value, list):
        if len(reference) != len(value):
            return [f"{where}: {len(reference)} entries vs {len(value)}"]
        return [d for k, (r, v) in enumerate(zip(reference, value)) for d in differences(r, v, f"{where}[{k}]")]
    if isinstance(reference, float) and isinstance(value, float | int) and not isinstance(value, bool):
        return (
            []
            if math.isclose(reference, value, rel_tol=1e-9, abs_tol=1e-15)
            else [f"{where}: {reference!r} vs {value!r}"]
        )
    return [] if reference == value and type(reference) is type(value) else [f"{where}: {reference!r} vs {value!r}"]


def test_every_shipped_spec_has_a_reference():
    assert {p.stem for p in SPECS} == {p.stem for p in REFERENCE.glob("*.json")}


@pytest.mark.slow
@pytest.mark.parametrize("spec_path", SPECS, ids=lambda p: p.stem)
def test_a_shipped_spec_gives_its_reference_numbers(spec_path):
    res = build(load_spec(spec_path))
    run_stages(res, progress=lambda _: None)
    document = json.loads(json.dumps(res.results("complete", None)))  # as results.json holds it
    document["robot"]["urdf"] = Path(document["robot"]["urdf"]).name
    reference = json.loads((REFERENCE / f"{spec_path.stem}.json").read_text())
    found = differences(reference, document)
    assert not found, "\n".join(found[:20])
