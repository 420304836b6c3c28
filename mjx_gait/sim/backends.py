"""The physics backends, one record each: what ``physics.backend`` names, where its physics
runs and how a rollout of a batch is made. Nothing else in the package branches on a backend's
name; adding a backend is one function and one line of :data:`REGISTRY`.

    mjx     MJX's JAX implementation: a `lax.scan` of `mjx.step` vmapped over the batch, on
            the JAX device (the GPU path), float32
    warp    the same through MJX's Warp implementation (MuJoCo Warp's kernels; warp-lang),
            on an NVIDIA GPU or Warp's CPU device
    mujoco  MuJoCo C's threaded `mujoco.rollout` on the host, reached through a host
            callback, float64 (several times faster on a CPU)

Imports nothing heavy at module level (no JAX, no MuJoCo): the command line reads
:data:`NAMES` before JAX starts.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

from mjx_gait.sim import checks


@dataclasses.dataclass(frozen=True)
class Rollout:
    """What a backend makes for one (timing, physics options, unroll) setting.

    Attributes:
      rollout: ``rollout(params, ctrl (N, steps, nu), w=None) -> sensors`` (N[, K], samples,
        nsensordata): in the nominal world, or in each of the drawn worlds `w`.
      params: the traced model data `rollout` takes (MJX's model and initial state; () for
        the host backend).
      slices: where each sensor field lies in `sensordata` (`model.sensor_slices`).
      host_rollout: the host backend's own rollout of controls (numpy in, numpy out), between
        two cacheable JAX programs (`evaluate.HostStages`); None on a device backend.
    """

    rollout: Callable
    params: object
    slices: dict
    host_rollout: Callable | None = None


@dataclasses.dataclass(frozen=True)
class Backend:
    """One physics backend.

    Attributes:
      name: its ``physics.backend`` name.
      on_device: whether its physics runs on the JAX devices (the batch is split over them;
        `physics.chunk: auto` follows the device's platform) or on the host's threads (one
        device calls it; chunked as on a CPU).
      module: the optional module it needs (checked before any work: :func:`check`), or None.
      make: ``make(timing, options, unroll) -> Rollout``.
      verify: a deeper check once its module imports (e.g. that MJX can use it), or None.
    """

    name: str
    on_device: bool
    module: str | None
    make: Callable[..., Rollout]
    verify: Callable[[], None] | None = None

    def check(self, error=checks.MissingDependency) -> None:
        """One line naming what to install when its optional module is missing (cheap: the
        module is looked up, not imported)."""
        if self.module is not None:
            checks.require(self.module, f"physics.backend: {self.name}", error=error)


def _mjx(impl: str):
    def make(timing, options, unroll: int) -> Rollout:
        from mjx_gait.sim import physics

        sim = physics.make_mjx(timing, options, impl=impl)

        def rollout(params, ctrl, w=None):
            if w is None:
                return physics.rollout_batch(params, ctrl, timing, unroll)
            return physics.rollout_worlds(params, ctrl, w, sim.targets, timing, unroll)

        return Rollout(rollout, sim.params, sim.slices)

    return make


def _mujoco(timing, options, unroll: int) -> Rollout:
    del unroll  # MuJoCo C steps one at a time
    from mjx_gait.sim import physics

    host = physics.MujocoSim(timing, options)

    def rollout(params, ctrl, w=None):
        del params
        if w is None:
            return physics.rollout_callback(host, ctrl)
        return physics.rollout_worlds_callback(host, ctrl, w)

    return Rollout(rollout, (), host.slices, host.rollout)


def _verify_warp() -> None:
    from mjx_gait.sim import mjwarp

    mjwarp.check_warp()


REGISTRY = {
    "mjx": Backend("mjx", on_device=True, module=None, make=_mjx("jax")),
    "warp": Backend("warp", on_device=True, module="warp", make=_mjx("warp"),
                    verify=_verify_warp),
    "mujoco": Backend("mujoco", on_device=False, module=None, make=_mujoco),
}
#: ``physics.backend`` choices: "auto" (:func:`resolve`) and every registered backend.
NAMES = ("auto", *REGISTRY)


def get(name: str) -> Backend:
    """The registered backend `name` (not "auto": :func:`resolve` first)."""
    if name not in REGISTRY:
        raise ValueError(f"backend: must be one of {', '.join(NAMES)}, got {name!r}")
    return REGISTRY[name]


def resolve(name: str, platform: str, warp_usable: Callable[[], bool]) -> str:
    """A backend name, "auto" resolved for the JAX `platform` ("cpu", "gpu", "tpu"): MuJoCo C
    on a CPU, Warp on an NVIDIA GPU where `warp_usable()`, else MJX."""
    if name == "auto":
        if platform == "cpu":
            return "mujoco"
        return "warp" if platform == "gpu" and warp_usable() else "mjx"
    get(name)
    return name
