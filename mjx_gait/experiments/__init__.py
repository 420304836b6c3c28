"""The shipped experiments (YAML configs, package data), found by name.

``mjx-gait run quick`` / ``config.load("paper")`` read ``mjx_gait/experiments/<name>.yaml``;
a path is used as it is. This module imports nothing heavy: the command line lists the names
in its ``--help`` before JAX is imported.
"""

from __future__ import annotations

from pathlib import Path

#: The directory of the shipped ``*.yaml`` files (inside the installed package).
DIR = Path(__file__).resolve().parent


def names() -> list[str]:
    """The shipped experiments' names (file stems), sorted."""
    return sorted(p.stem for p in DIR.glob("*.yaml"))


def find(name_or_path: str | Path) -> Path:
    """The config file for `name_or_path`: an existing file as it is; else a shipped experiment
    named by its stem (``quick``), its file name (``quick.yaml``) or the checkout's path to it
    (``experiments/quick.yaml``, so README's commands work from any directory). Anything else
    comes back unchanged (the caller reports it as not found)."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = DIR / (path.name if path.suffix in (".yaml", ".yml") else f"{path.name}.yaml")
    bare = path.parent == Path(".") or path.parent.name == "experiments"
    return shipped if bare and shipped.is_file() else path
