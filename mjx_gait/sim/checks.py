"""One-line checks shared by every layer: a setting out of range (:func:`need`) and an optional
dependency that is missing (:func:`require` before any work starts, :func:`load` where the
dependency is imported), and a YAML file read with its errors' line (:func:`read_yaml`: configs,
robot.yaml). Imports nothing heavy (no JAX, no MuJoCo, no NumPy): the command line uses it
before the heavy imports.

Every message is one line that names what to install; the command line prints it as
``error: <message>`` and exits with status 2:

    algorithm: cmaes needs evosax: pip install -e '.[compare]'

The optional dependencies (:data:`INSTALL`): evosax (``algorithm: cmaes``), pymoo and scipy
(``benchmarks/compare.py``), warp-lang (``physics.backend: warp``), and two programs outside
Python: ffmpeg (MP4 output) and an offscreen OpenGL, EGL or OSMesa (every clip and replay;
found by :func:`mjx_gait.app.render.check_gl`).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import platform
import sys

import yaml

#: The evaluation's duration (s of gait after the settle): the paper's 12 s, every default's.
DEFAULT_SECONDS = 12.0
#: The longest evaluation ``eval.seconds`` and the command lines accept (s); the shortest is
#: one 30 ms sensor sample (`mjx_gait.sim.model.SAMPLE_S`).
MAX_SECONDS = 600.0

#: Debian packages of each offscreen OpenGL platform (`mjx_gait.app.render.GL_BACKENDS`).
GL_PACKAGES = {"egl": "libegl1 libegl-mesa0 libgl1-mesa-dri", "osmesa": "libosmesa6"}

#: How to get each optional dependency (a Python module's top-level name, or "ffmpeg" / "gl").
INSTALL = {
    "evosax": "pip install -e '.[compare]'",
    "pymoo": "pip install -e '.[compare]'",
    "scipy": "pip install -e '.[compare]'",
    "warp": "pip install -e '.[warp]'",
    "ffmpeg": "apt-get install ffmpeg (Debian) or pip install imageio-ffmpeg",
    "gl": f"apt-get install {GL_PACKAGES['egl']} (EGL) or {GL_PACKAGES['osmesa']} (OSMesa), "
          "or set MUJOCO_GL",
}
#: The name a dependency is installed by, where it is not its module's.
NAMES = {"warp": "warp-lang", "gl": "an offscreen OpenGL (EGL or OSMesa)"}


class MissingDependency(ImportError):
    """An optional dependency is not installed; ``str(e)`` is one line naming what to
    install."""


def need(ok: bool, key: str, what: str, value, error: type[Exception] = ValueError) -> None:
    """Raises ``error("key: what, got value")`` unless `ok` (a setting's range check)."""
    if not ok:
        raise error(f"{key}: {what}, got {value!r}")


def missing(needs: str, dependency: str) -> str:
    """The one line: ``"<needs> needs <dependency>: <how to install it>"``.

    Args:
      needs: what needs it, as the user wrote it (``"algorithm: cmaes"``, ``"--out x.mp4"``).
      dependency: a key of :data:`INSTALL`.
    """
    return f"{needs} needs {NAMES.get(dependency, dependency)}: {INSTALL[dependency]}"


def available(module: str) -> bool:
    """Whether the top-level package of `module` can be imported, without importing it (a
    ``sys.modules`` entry of None, as tests set, counts as missing)."""
    top = module.split(".")[0]
    if top in sys.modules:
        return sys.modules[top] is not None
    try:
        return importlib.util.find_spec(top) is not None
    except (ImportError, ValueError):
        return False


def require(module: str, needs: str, error: type[Exception] = MissingDependency) -> None:
    """Raises ``error(missing(needs, module))`` unless `module` is installed (cheap: nothing
    is imported). Call it before any work starts."""
    if not available(module):
        raise error(missing(needs, module.split(".")[0]))


def load(module: str, needs: str):
    """``importlib.import_module(module)``, or :class:`MissingDependency` naming the install
    when it (or a module it imports) is not installed."""
    top = module.split(".")[0]
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        itself = e.name is None or module == e.name or module.startswith(f"{e.name}.")
        why = "" if itself else f" ({e})"  # a module it imports is missing
        raise MissingDependency(missing(needs, top) + why) from None


def machine() -> dict:
    """This host: ``{"cpu": the CPU model (/proc/cpuinfo's model name, else platform's),
    "cores": the core count}``."""
    cpu = ""
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((line.split(":", 1)[1].strip() for line in fh
                        if line.startswith("model name")), "")
    except OSError:
        pass
    return {"cpu": cpu or platform.processor() or platform.machine(), "cores": os.cpu_count()}


class _DuplicateKey(yaml.YAMLError):
    def __init__(self, key, mark):
        super().__init__(f"duplicate key {key!r}")
        self.key, self.mark = key, mark


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses a mapping with a key twice (PyYAML keeps the last)."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, (str, int, float, bool)) or key is None:
                if key in seen:
                    raise _DuplicateKey(key, key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep)


def yaml_load(text: str):
    """`text` as YAML (a SafeLoader: no arbitrary objects), a mapping's key twice refused.

    Raises:
      yaml.YAMLError: malformed, or a duplicate key.
    """
    return yaml.load(text, Loader=_UniqueKeyLoader)


def read_yaml(path, error: type[Exception] = ValueError):
    """The YAML document of the file `path` (:func:`yaml_load`).

    Raises:
      error: one line naming the file and what is wrong: "malformed YAML (line N)",
        "duplicate key 'k' (line N)" or "cannot read: ...".
    """
    try:
        with open(path, encoding="utf-8") as f:
            return yaml_load(f.read())
    except _DuplicateKey as e:
        raise error(f"{path}: duplicate key {e.key!r} (line {e.mark.line + 1})") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise error(f"{path}: malformed YAML{where}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise error(f"{path}: cannot read: {e}") from None
