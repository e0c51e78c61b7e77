"""README "What you see when you open a recording": s2's recording opened as a new user
opens it — rerun's web viewer (``rerun --serve-web``) in headless Chromium — shows data
in every plot, on the timeline it opens on (``sim_time``, at the end of the drive) and
with the cursor halfway: the GA's three plots too, which used to be empty there. Checked from the picture, panel by
panel (`scripts/screenshot_rrd.py`'s ``PANELS``, the blueprint's layout). Skipped, with
the reason, where Chromium or websocket-client is not installed (``.ci/run`` installs
Chromium)."""

import shutil
import subprocess
import sys

import pytest

from conftest import ROOT, SCENARIOS, load_script
from gaplan_mj.cli import main

#: strongly coloured pixels a panel must hold: a plot's curve across the part checked
#: is some hundreds (an empty plot, its grid and labels: none; a text panel: none)
MIN_PLOT = 150
MIN_VIEW = 500


def _tool():
    return load_script("screenshot_rrd")


@pytest.mark.skipif(not any(shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")),
                    reason="no Chromium here (Debian: apt-get install chromium); the recording is not checked in a browser")
def test_every_panel_of_s2_shows_data_when_the_file_opens(tmp_path):
    pytest.importorskip("websocket", reason="websocket-client (dev extra) drives Chromium over the DevTools protocol")
    from PIL import Image

    assert main([str(SCENARIOS / "s2.yaml"), "--out", str(tmp_path / "s2.rrd"), "--summary", str(tmp_path / "s2.json"),
                 "--quiet", "--no-pictures"]) == 0
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "screenshot_rrd.py"), str(tmp_path / "s2.rrd"), str(tmp_path / "s2.png"),
                          "--at", "open,half", "--timeout", "240"], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-2000:]
    tool = _tool()
    shots = {at: Image.open(tmp_path / f"s2-{at}.png") for at in ("open", "half")}
    for at, img in shots.items():
        counts = {name: tool.coloured_pixels(img, box) for name, box in tool.PANELS.items()}
        need = {name: MIN_PLOT if name.startswith(("GA", "drive")) else MIN_VIEW for name in counts if name != "3-D scene"}
        short = {name: counts[name] for name, n in need.items() if counts[name] < n}
        assert not short, f"panels without data ({at}): {short} (all: {counts}); see {tmp_path / f's2-{at}.png'}"
        assert tool.coloured_pixels(img, (0.60, 0.66, 1.0, 0.85)) < MIN_PLOT  # the documents: the measure tells text from data
    # halfway the robot is elsewhere: the top view and the chase view differ from the end's
    import numpy as np

    a, b = (np.asarray(shots[k].convert("L"), float) for k in ("open", "half"))
    h, w = a.shape
    assert np.abs(a[: int(0.52 * h), : int(0.6 * w)] - b[: int(0.52 * h), : int(0.6 * w)]).mean() > 1.0
