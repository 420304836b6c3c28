"""report.html in a real browser: headless Chromium (Debian: apt-get install
chromium-headless-shell, or chromium) loads the page, the objective-space figure renders, and
clicking a point selects its gait (names it and points the player at its clip). Skipped when no
Chromium is installed (a failure on CI, which installs it: tests/conftest.py).

No browser-automation dependency: ``--dump-dom`` prints the DOM after the page's script ran,
and ``report.html#select=NAME`` makes the page dispatch a click on NAME's point on load (the
same handler a user's click runs); ``--screenshot`` shows what was drawn.
"""

import io
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from mjx_gait.app import page as page_lib
from test_report_html import make_run

#: the browsers tried, in order: Debian's chromium (a full browser), its chromium-headless-shell
#: (the headless-only build, much smaller: what .ci/run installs), other distributions' names
BROWSERS = ("chromium", "chromium-headless-shell", "chromium-browser", "google-chrome")
CHROMIUM = next((p for p in map(shutil.which, BROWSERS) if p), None)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="no chromium (apt-get install chromium-headless-shell, or chromium)")


def _chromium(tmp_path, url, *args):
    profile = tmp_path / f"profile{len(list(tmp_path.glob('profile*')))}"
    # --headless: the full browser's headless mode; chromium-headless-shell is headless
    # whatever the flags and accepts it (its --dump-dom and --screenshot are the same)
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--no-first-run", f"--user-data-dir={profile}", "--virtual-time-budget=3000", *args,
           url]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=90)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    run = make_run(tmp_path_factory.mktemp("run") / "run", names=["T1", "T2", "T3", "T5"],
                   plots=False)
    page = page_lib.write_html(run, video=True, seconds=0.3, fps=5, width=96, height=72,
                               video_format="gif", log=io.StringIO())
    return page


@pytest.mark.slow
def test_click_selects_a_gait(report, tmp_path):
    p = _chromium(tmp_path, report.as_uri() + "#select=T3", "--dump-dom")
    assert p.returncode == 0, p.stderr[-2000:]
    dom = p.stdout
    assert 'id="space" ' in dom and 'data-selected="T3"' in dom
    assert 'id="sel-name" class="note">T3: w = (0, 0, 1)' in dom
    assert '<img id="sel-clip" alt="clip of the selected gait" src="videos/T3.gif">' in dom
    # the selected gait's points, ours and the paper's, on each of the 3 panels, and no other
    assert dom.count('class="pt on" data-name="T3"') == 6 and dom.count('class="pt on"') == 6
    p = _chromium(tmp_path, report.as_uri(), "--dump-dom")  # no click: nothing selected
    assert "No gait selected." in p.stdout and 'data-selected="' not in p.stdout


def test_figure_renders(report, tmp_path):
    shot = tmp_path / "shot.png"
    p = _chromium(tmp_path, report.as_uri(), "--window-size=1200,900", f"--screenshot={shot}")
    assert p.returncode == 0 and shot.is_file(), p.stderr[-2000:]
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    # T1's points are drawn in the palette's first colour, #1f77b4, and nothing else is
    blue = np.all(np.abs(img - [0x1F, 0x77, 0xB4]) <= 12, axis=-1)
    assert blue.sum() > 100, blue.sum()
    rows, cols = np.nonzero(blue)
    assert cols.max() - cols.min() > 400  # on more than one panel, side by side
