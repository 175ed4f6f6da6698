"""run.rrd in Rerun's web viewer, in a real browser (headless Chromium), when Chromium is installed.

The screenshot is kept under the run directory and copied to logs/browser-check/ (a CI artefact).
"""

import shutil

import numpy as np
import pytest
from matplotlib import image

from pipeline.cli import main
from pipeline.run.screenshot import find_chromium

from specs import ROOT

pytestmark = pytest.mark.slow


@pytest.mark.skipif(find_chromium() is None, reason="Chromium is not installed (Debian: apt-get install chromium)")
def test_the_web_viewer_draws_the_run(short_run):
    _, run, _ = short_run
    shot = run / "figures" / "rerun_web.png"
    assert main(["screenshot", str(run), "--out", str(shot)]) == 0
    keep = ROOT / "logs" / "browser-check"
    keep.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(shot, keep / "rerun_web.png")
    pixels = image.imread(shot)[..., :3]
    assert pixels.shape[0] > 500 and pixels.shape[1] > 1000
    assert len(np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 500  # not a blank page
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    # the recording itself is drawn, not only the viewer's frame: Fig. 2's red and blue halves of F
    assert np.sum((r > 0.6) & (g < 0.45) & (b < 0.45)) > 2000
    assert np.sum((b > 0.55) & (r < 0.4) & (g < 0.6)) > 2000
