"""README's layout table names every module of the package, and only modules that exist."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _layout_rows():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Layout"):]
    section = section[:section.find("\n## ", 4)] if "\n## " in section[4:] else section
    return [line for line in section.splitlines() if line.startswith("| `")]


def test_readme_layout_lists_every_module():
    named = set()
    for row in _layout_rows():
        first = row.split("|")[1]
        named |= set(re.findall(r"`([^`]+)`", first))
    modules = {f"mjx_gait/{p.name}" for p in (ROOT / "mjx_gait").glob("*.py")
               if p.name != "__init__.py"}
    listed = {n for n in named if n.startswith("mjx_gait/")}
    assert modules - listed == set(), f"modules missing from README's layout: {modules - listed}"
    assert listed - modules == set(), f"README lists modules that do not exist: {listed - modules}"
    for path in named:
        assert (ROOT / path.rstrip("/")).exists(), f"README's layout names a missing path {path}"
