"""genomes -> CPG targets -> physics -> objectives, in one jitted call.

    >>> from mjx_gait.evaluate import evaluate
    >>> result = evaluate(genomes)            # genomes (N, 7)
    >>> result.objectives                      # (N, 3): vibration (g), velocity (mm/s), wsm (mm)
    >>> result.details.fallen                  # (N,) bool, and more diagnostics

Command line, for one genome (A_FL,A_HL,K_FL,K_HL,O_FL,O_HL,w_sw in degrees and rad/s):

    python -m mjx_gait.evaluate --genome 40,30,40,20,-5,10,10 [--seconds 12] [--backend auto]
                                [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import sys
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from mjx_gait import cpg, model, objectives, physics
from mjx_gait import genome as genome_lib


class EvalResult(NamedTuple):
    """objectives (N, 3) in the order (vibration g, velocity mm/s, wsm mm); details: the rest."""

    objectives: jax.Array
    details: objectives.Measures


@dataclasses.dataclass(frozen=True)
class EvalOptions:
    """How a genome becomes a gait and how the gait is measured (the model is `options`).

    Attributes:
      measure: the WSM and accelerometer definitions (`objectives.MeasureOptions`).
      knee_lift: knee flexion in swing, "amplitude" (A / 2) or "fixed" (`cpg.KNEE_LIFT`).
      knee_swing_deg: the flexion at mid-swing (degrees) when knee_lift is "fixed".
    """

    measure: objectives.MeasureOptions = objectives.MeasureOptions()
    knee_lift: str = cpg.KNEE_LIFT
    knee_swing_deg: float = cpg.KNEE_SWING_DEG

    def __post_init__(self):
        cpg.check_knee_lift(self.knee_lift)


def make_evaluate_fn(timing: physics.Timing, backend: str = "auto",
                     options: model.PhysicsOptions | None = None,
                     unroll: int = 1,
                     eval_options: EvalOptions = EvalOptions()) -> tuple[Callable, tuple]:
    """A pure, traceable `fn(params, genomes (N, 7)) -> EvalResult`, and its `params`.

    `params` (for MJX: the model and initial state) is passed as an argument rather than closed
    over, so the model's arrays are not baked into the compiled program as constants. `fn`
    closes over static settings only; use it inside a larger jitted function (the GA's
    generation step) or jit it. With the `mujoco` backend the physics runs on the host through
    `jax.pure_callback`, so `fn` is still jittable and scannable. `unroll` is the MJX inner
    scan's unroll factor (a GPU latency knob; results are the same). `eval_options`: the knee
    rule and the objective definitions (defaults: the paper-faithful set, docs/fidelity.md).
    """
    backend = physics.resolve_backend(backend)
    options = options or model.PhysicsOptions()
    if backend == "mjx":
        sim = physics.make_mjx(timing, options)
        slices, params = sim.slices, sim.params

        def rollout(params, ctrl):
            return physics.rollout_batch(params, ctrl, timing, unroll)
    else:
        host = physics.MujocoSim(timing, options)
        slices, params = host.slices, ()

        def rollout(params, ctrl):
            del params
            return physics.rollout_callback(host, ctrl)

    def fn(params, genomes: jax.Array) -> EvalResult:
        eo = eval_options
        ctrl = physics.controls(genomes, timing, eo.knee_swing_deg, eo.knee_lift, options.servo)
        samples = model.split_sensordata(rollout(params, ctrl), slices)
        obj = objectives.compute(samples, timing.sample_period_s, eo.measure)
        return EvalResult(obj.stacked(), obj)

    return fn, params


def make_timing(seconds: float = 12.0, options: model.PhysicsOptions | None = None,
                **timing) -> physics.Timing:
    """Timing for `seconds` of gait at the options' (default: the model's) timestep."""
    options = options or model.PhysicsOptions()
    dt = options.timestep_s or float(model.load(options).opt.timestep)
    return physics.Timing(seconds=seconds, timestep_s=dt, **timing)


class Evaluator:
    """A compiled evaluation for one (duration, backend, physics options) setting.

    Args:
      seconds: gait duration (s) measured by the objectives.
      backend: 'auto' (MJX on GPU, MuJoCo C on CPU), 'mjx' or 'mujoco'.
      options: physics overrides (timestep, solver iterations).
      unroll: MJX inner-scan unroll (GPU latency knob; same results).
      eval_options: knee rule and objective definitions (`EvalOptions`).
      **timing: other `physics.Timing` fields (sample_s, ramp_s, hold_s).
    """

    def __init__(self, seconds: float = 12.0, backend: str = "auto",
                 options: model.PhysicsOptions | None = None, unroll: int = 1,
                 eval_options: EvalOptions = EvalOptions(), **timing):
        self.backend = physics.resolve_backend(backend)
        self.timing = make_timing(seconds, options, **timing)
        fn, self._params = make_evaluate_fn(self.timing, self.backend, options, unroll,
                                            eval_options)
        self._fn = jax.jit(fn)

    def __call__(self, genomes) -> EvalResult:
        genomes = jnp.asarray(genomes, jnp.float32)
        if genomes.ndim != 2 or genomes.shape[-1] != genome_lib.NUM_GENES:
            raise ValueError(f"genomes: expected shape (N, 7), got {genomes.shape}")
        return self._fn(self._params, genomes)


@functools.lru_cache(maxsize=4)
def _cached_evaluator(seconds: float, backend: str, options: model.PhysicsOptions,
                      eval_options: EvalOptions) -> Evaluator:
    return Evaluator(seconds, backend, options, eval_options=eval_options)


def evaluate(genomes, seconds: float = 12.0, backend: str = "auto",
             options: model.PhysicsOptions | None = None,
             eval_options: EvalOptions = EvalOptions()) -> EvalResult:
    """Scores a batch of genomes: (N, 7) -> EvalResult(objectives (N, 3), details).

    Compiles once per (N, seconds, backend, options); later calls with the same shapes reuse it.
    """
    backend = physics.resolve_backend(backend)
    return _cached_evaluator(float(seconds), backend, options or model.PhysicsOptions(),
                             eval_options)(genomes)


def _main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m mjx_gait.evaluate",
        description="Evaluate one CPG genome on the simulated ERS-7 and print its objectives.",
    )
    p.add_argument("--genome", required=True,
                   help="A_FL,A_HL,K_FL,K_HL,O_FL,O_HL,w_sw (degrees x6, rad/s)")
    p.add_argument("--seconds", type=float, default=12.0, help="gait duration (s), default 12")
    p.add_argument("--backend", default="auto", choices=physics.BACKENDS,
                   help="physics: auto (MJX on GPU, MuJoCo C on CPU), mjx or mujoco")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    try:
        x = genome_lib.parse_genome(args.genome)
        if not args.seconds > 0 or not np.isfinite(args.seconds):
            raise ValueError(f"--seconds: must be a positive number, got {args.seconds}")
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    res = evaluate(x[None, :], seconds=args.seconds, backend=args.backend)
    d = res.details
    out = {
        "vibration": float(d.vibration[0]),
        "velocity": float(d.velocity[0]),
        "wsm": float(d.wsm[0]),
        "fallen": bool(d.fallen[0]),
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(f"vibration {out['vibration']:.4f} g")
        print(f"velocity  {out['velocity']:.2f} mm/s")
        print(f"wsm       {out['wsm']:.2f} mm (min {float(d.wsm_min[0]):.2f} mm)")
        print(f"fallen    {out['fallen']}")
    return 0


if __name__ == "__main__":
    sys.exit(_main())
