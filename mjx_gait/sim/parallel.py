"""Devices and hosts: how a physics batch is split, what is replicated, hosts in step.

Two ways to spread the MJX (or Warp) physics over devices:
  - `ChunkedEvaluator` (`physics.chunk: N`): the batch in chunks of N gaits, each by one
    one-device executable, chunk j on device j mod D: bitwise the same results on any device
    count of one host (docs/design.md#reproducibility).
  - `evaluate_batch` (`physics.chunk: null`): one program, the batch split over every device
    (a 1-D mesh named "batch", `jax.shard_map`), padded to a multiple of the device count, the
    optimiser state (a few kB) replicated; several hosts join through `jax.distributed`
    (:func:`maybe_init_distributed`) and meet at a coordination-service barrier after
    compiling (:func:`barrier`).
The MuJoCo C backend runs on one device (its host threads use every core already).
"""

from __future__ import annotations

import os
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np


def pad_rows(x, size: int):
    """`x` (N, ...) padded to `size` rows with copies of its first row (dropped after use, so
    never selected); numpy in, numpy out; jax in, jax out."""
    num = x.shape[0]
    if size <= num:
        return x
    xp = np if isinstance(x, np.ndarray) else jnp
    return xp.concatenate([x, xp.broadcast_to(x[:1], (size - num,) + x.shape[1:])])


def batch_layout(num: int, devices=None) -> tuple[jax.sharding.NamedSharding | None, int]:
    """How a flat batch of `num` gaits is laid out over `devices` (default: all).

    Returns (sharding, padded size): the batch axis is split over a 1-D mesh named "batch";
    a batch not divisible by the device count is padded up to the next multiple (the padding
    rows are copies of the first genome, evaluated and then dropped, so they are never
    selected). One device: (None, num), nothing changes.
    """
    devices = jax.devices() if devices is None else devices
    if len(devices) == 1:
        return None, num
    mesh = jax.sharding.Mesh(np.asarray(devices), ("batch",))
    padded = -(-num // len(devices)) * len(devices)
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch")), padded


def chunk_layout(num: int, chunk: int) -> tuple[int, int]:
    """(rows per chunk, chunks) for `num` gaits in chunks of at most `chunk`: a function of
    `num` and `chunk` only, never of the device count."""
    size = max(1, min(chunk, num))
    return size, -(-num // size)


class ChunkedEvaluator:
    """`evaluate_fn` on a batch in fixed-size chunks, each by one one-device executable.

    The batch (N, 7) is cut into chunks of `min(chunk, N)` gaits (the last padded with copies
    of the first genome, dropped after); chunk j runs on local device j mod D; the chunks of
    one device run in sequence, the devices in parallel (JAX's asynchronous dispatch). Every
    chunk is evaluated by the same program, compiled for one device and `size` gaits, at the
    same place in the batch, so a gait's float32 result is bitwise the same on 1 or D
    devices (docs/design.md#reproducibility). A D-device program (`evaluate_batch`) is not:
    XLA compiles the per-device slice differently inside a partitioned program.

    Not traceable: call it between jitted steps (`optimizer.make_generation_step` with
    `chunk`). One host (its local devices).

    Args:
      evaluate_fn: `fn(params, genomes (n, 7)[, world_key]) -> pytree of (n, ...)`.
      params: its parameters (copied to every device once).
      chunk: most gaits per chunk.
      devices: the devices to use (default: this process's).
    """

    def __init__(self, evaluate_fn: Callable, params, chunk: int, devices=None):
        if chunk < 1:
            raise ValueError(f"chunk: must be >= 1, got {chunk}")
        self.devices = list(devices or jax.local_devices())
        self.chunk = chunk
        self._fn = jit_evaluate(evaluate_fn)
        self._params = [jax.device_put(params, d) for d in self.devices]

    def __call__(self, genomes: jax.Array, world_key: jax.Array | None = None):
        num = genomes.shape[0]
        size, count = chunk_layout(num, self.chunk)
        rows = pad_rows(np.asarray(genomes), size * count)
        outs = []
        for j in range(count):
            dev = self.devices[j % len(self.devices)]
            args = (self._params[j % len(self.devices)],
                    jax.device_put(rows[j * size:(j + 1) * size], dev))
            if world_key is not None:
                args += (jax.device_put(world_key, dev),)
            outs.append(self._fn(*args))
        first = self.devices[0]
        return jax.tree.map(
            lambda *xs: jnp.concatenate([jax.device_put(x, first) for x in xs])[:num], *outs)


def jit_evaluate(evaluate_fn: Callable) -> Callable:
    """`jax.jit(evaluate_fn)`, or, for an evaluate function with `host_stages` (MuJoCo C:
    `evaluate.HostStages`), its two JAX stages jitted apart with the host rollout between
    them: the same numbers, by programs without a host callback, which JAX's persistent
    compilation cache keeps across processes. Call it as `evaluate_fn` (not traceable then)."""
    stages = getattr(evaluate_fn, "host_stages", None)
    if stages is None:
        return jax.jit(evaluate_fn)
    prepare, finish = jax.jit(stages.prepare), jax.jit(stages.finish)

    def staged(*args):
        inputs = prepare(*args)
        inputs = inputs if isinstance(inputs, tuple) else (inputs,)
        sensors = stages.rollout(*inputs)  # MuJoCo C reads numpy, MuJoCo Warp the device
        genomes = args[1]  # the measures on the genomes' device (a chunk's)
        device = next(iter(genomes.devices())) if isinstance(genomes, jax.Array) else None
        return finish(jax.device_put(sensors, device))

    return staged


def evaluate_batch(evaluate_fn: Callable, params, genomes: jax.Array,
                   shard: bool = True, world_key: jax.Array | None = None):
    """`evaluate_fn(params, genomes)` on an (N, 7) batch, split over every device when `shard`.

    `world_key`: the generation's worlds for a randomised `evaluate_fn` (called
    `evaluate_fn(params, genomes, world_key)`, the key replicated on every device), else None.

    Traceable (use it inside the generation step). Each device runs the one-device program on
    its slice (`jax.shard_map`; the model `params` replicated); the result is gathered back to
    (N, ...). The program is compiled for N / D gaits as part of a D-device program, so its
    float32 results depend on the device count D; `ChunkedEvaluator` does not.
    """
    if world_key is not None:
        key_data = jax.random.key_data(world_key)
        impl = jax.random.key_impl(world_key)
        inner = evaluate_fn
        evaluate_fn = lambda p, g, k: inner(  # noqa: E731
            p, g, jax.random.wrap_key_data(k, impl=impl))
        extra, extra_spec = (key_data,), (jax.sharding.PartitionSpec(),)
    else:
        extra, extra_spec = (), ()
    num = genomes.shape[0]
    spec = jax.sharding.PartitionSpec
    sharding, padded = batch_layout(num) if shard else (None, num)
    if sharding is None:
        return evaluate_fn(params, genomes, *extra)
    genomes = pad_rows(genomes, padded)
    # check_vma off: MJX's internal scans mix replicated (model) and per-device values
    per_device = jax.shard_map(evaluate_fn, mesh=sharding.mesh,
                               in_specs=(spec(), spec("batch"), *extra_spec),
                               out_specs=spec("batch"), check_vma=False)
    return jax.tree.map(lambda a: a[:num], per_device(params, genomes, *extra))


def replicated_sharding():
    """Replicated outputs, so every process can read the (small) carry and metrics."""
    if jax.device_count() == 1:
        return None
    mesh = jax.sharding.Mesh(np.asarray(jax.devices()), ("batch",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())


def replicate(tree):
    """Places a pytree (e.g. the MJX model, the GA carry) on every device, of every process
    (each process holds the same values); unchanged on one device."""
    sharding = replicated_sharding()
    if sharding is None:
        return tree

    def put(a):
        if isinstance(a, jax.Array) and jax.dtypes.issubdtype(a.dtype, jax.dtypes.prng_key):
            return jax.random.wrap_key_data(put(jax.random.key_data(a)),
                                            impl=jax.random.key_impl(a))
        host = np.asarray(a)
        return jax.make_array_from_callback(host.shape, sharding, lambda idx: host[idx])

    return jax.tree.map(put, tree)


def barrier(name: str, timeout_s: float = 3600.0) -> None:
    """Waits until every process reaches `name`, through the coordination service (not a
    device collective, whose CPU rendezvous times out after 30 s while a host still compiles)."""
    from jax._src import distributed  # the client jax.distributed.initialize() made

    distributed.global_state.client.wait_at_barrier(name, int(timeout_s * 1e3))


def maybe_init_distributed() -> None:
    """Multi-host: `jax.distributed.initialize()` when the coordinator settings are present.

    Set JAX_COORDINATOR_ADDRESS (host:port of process 0), JAX_NUM_PROCESSES and
    JAX_PROCESS_ID on every host (or run under SLURM / Open MPI, which JAX detects itself when
    JAX_COORDINATOR_ADDRESS is set).
    """
    addr = os.environ.get("JAX_COORDINATOR_ADDRESS")
    if not addr:
        return
    kw = {"coordinator_address": addr}
    if "JAX_NUM_PROCESSES" in os.environ:
        kw["num_processes"] = int(os.environ["JAX_NUM_PROCESSES"])
    if "JAX_PROCESS_ID" in os.environ:
        kw["process_id"] = int(os.environ["JAX_PROCESS_ID"])
    jax.distributed.initialize(**kw)
