"""mjx_gait: multiobjective GA tuning of a CPG crawl gait for the Sony AIBO ERS-7 in MuJoCo MJX.

Rebuilds the system of Oliveira, Santos, Costa, Rocha, Ferreira, "Multiobjective Optimization of
a Quadruped Robot Locomotion using a Genetic Algorithm" with whole populations scored in one
compiled call.

Importing the package sets one XLA flag before JAX starts: on a small CPU a batched MJX scan
of a few hundred worlds deadlocks in XLA's concurrency-optimised scheduler (docs/design.md#the-xla-cpu-scheduler-workaround); turning
that scheduler off fixes it. It only touches the CPU backend.
"""

import os as _os

_FLAG = "--xla_cpu_enable_concurrency_optimized_scheduler=false"
if _FLAG.split("=")[0] not in _os.environ.get("XLA_FLAGS", ""):
    _os.environ["XLA_FLAGS"] = (_os.environ.get("XLA_FLAGS", "") + " " + _FLAG).strip()

__version__ = "0.1.0"

# The public API, imported on first use (importing mjx_gait starts no JAX backend and imports
# no JAX at all: `mjx-gait --help` stays fast). `run`, `evaluate`, `config` and `replay` are the
# modules (a function of the same name would be replaced by the submodule once it is imported):
#   mjx_gait.run.run(cfg, "runs/x")   mjx_gait.evaluate.evaluate(genomes)   mjx_gait.load_run(dir)
_API = {
    "load_run": ("mjx_gait.app.results", "load_run"),
    "RunResult": ("mjx_gait.app.results", "RunResult"),
    "Config": ("mjx_gait.config", "Config"),
    "ConfigError": ("mjx_gait.config", "ConfigError"),
    "load_config": ("mjx_gait.config", "load"),
    "Evaluator": ("mjx_gait.evaluate", "Evaluator"),
    "experiments": ("mjx_gait.experiments", None),
    "run": ("mjx_gait.run", None),
    "evaluate": ("mjx_gait.evaluate", None),
    "config": ("mjx_gait.config", None),
    "replay": ("mjx_gait.replay", None),
}
__all__ = sorted(_API)


def __getattr__(name):
    if name not in _API:
        raise AttributeError(f"module 'mjx_gait' has no attribute {name!r}")
    import importlib

    module, attr = _API[name]
    value = importlib.import_module(module)
    return value if attr is None else getattr(value, attr)


def __dir__():
    return sorted(set(globals()) | set(_API))
