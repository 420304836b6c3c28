"""mjx_gait: multiobjective GA tuning of a CPG crawl gait for the Sony AIBO ERS-7 in MuJoCo MJX.

Rebuilds the system of Oliveira, Santos, Costa, Rocha, Ferreira, "Multiobjective Optimization of
a Quadruped Robot Locomotion using a Genetic Algorithm" with whole populations scored in one
compiled call.

Importing the package sets one XLA flag before JAX starts: on a small CPU a vmapped MJX scan
of a few hundred worlds deadlocks in XLA's concurrency-optimised scheduler (docs/design.md#the-xla-cpu-scheduler-workaround); turning
that scheduler off fixes it. It only touches the CPU backend.
"""

import os as _os

_FLAG = "--xla_cpu_enable_concurrency_optimized_scheduler=false"
if _FLAG.split("=")[0] not in _os.environ.get("XLA_FLAGS", ""):
    _os.environ["XLA_FLAGS"] = (_os.environ.get("XLA_FLAGS", "") + " " + _FLAG).strip()

__version__ = "0.1.0"
