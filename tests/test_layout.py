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


CORE = ("genome", "cpg", "model", "worlds", "physics", "objectives", "evaluate", "scalarize",
        "normalize", "ga", "nsga2", "moead", "cmaes", "optimizer", "parallel")
APP = ("run", "rundir", "report", "figures", "replay", "trajectory", "render", "video")


def _imported_modules(path: Path) -> set:
    import ast

    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "mjx_gait":
                names |= {a.name for a in node.names}
            elif node.module.startswith("mjx_gait."):
                names.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            names |= {a.name.split(".")[1] for a in node.names if a.name.startswith("mjx_gait.")}
    return names


def test_the_pure_core_imports_no_app_module():
    for mod in CORE:
        bad = _imported_modules(ROOT / "mjx_gait" / f"{mod}.py") & set(APP)
        assert not bad, f"mjx_gait/{mod}.py imports app modules {bad}"


def test_importing_any_module_starts_no_jax_backend():
    """Multi-host runs call jax.distributed.initialize() after importing the package, which
    fails once anything has started JAX's backend (a module-level jnp array does)."""
    import subprocess
    import sys

    code = ("import importlib, pkgutil, mjx_gait\n"
            "for m in pkgutil.iter_modules(mjx_gait.__path__):\n"
            "    importlib.import_module('mjx_gait.' + m.name)\n"
            "from jax._src import xla_bridge\n"
            "assert not xla_bridge._backends, 'a module started a JAX backend at import'\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr[-2000:]
