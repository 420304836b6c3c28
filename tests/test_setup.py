"""What a new user's set-up relies on: the README's system packages are the ones .ci/run
installs."""

import re
import shlex
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]


def _readme_packages() -> list[str]:
    """The packages of the README's `apt-get install` line (its Install section)."""
    lines = [ln for ln in (ROOT / "README.md").read_text().splitlines()
             if "apt-get install" in ln]
    assert len(lines) == 1, lines
    words = shlex.split(lines[0].split("apt-get install", 1)[1], comments=True)
    return [w for w in words if not w.startswith("-")]


def test_readme_installs_what_ci_installs():
    ci = re.findall(r"missing\+=\(([a-z0-9][a-z0-9.+-]*)\)", (ROOT / ".ci" / "run").read_text())
    assert ci and sorted(ci) == sorted(_readme_packages())
    assert "chromium-headless-shell" in ci  # the browser tests' (tests/test_report_browser.py)

