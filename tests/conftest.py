import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from pipeline.arm import FreeFloatingArm  # noqa: E402


@pytest.fixture(scope="session")
def paper_arm():
    return FreeFloatingArm(ROOT / "robots" / "paper_2link.urdf")
