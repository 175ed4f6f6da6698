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
