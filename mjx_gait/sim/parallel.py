"""Devices and hosts: how a physics batch is split, what is replicated, hosts in step.

With the MJX backend the flat batch of gaits is split over every device (a 1-D mesh named
"batch", `jax.shard_map`: each device runs the one-device program on its slice), padded to a
multiple of the device count; the optimiser state (a few kB) is replicated. Several hosts join
through `jax.distributed` (:func:`maybe_init_distributed`); they meet at a coordination-service
barrier after compiling (:func:`barrier`). The MuJoCo C backend runs on one device (its host
threads use every core already).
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


def evaluate_batch(evaluate_fn: Callable, params, genomes: jax.Array,
                   shard: bool = True, world_key: jax.Array | None = None):
    """`evaluate_fn(params, genomes)` on an (N, 7) batch, split over every device when `shard`.

    `world_key`: the generation's worlds for a randomised `evaluate_fn` (called
    `evaluate_fn(params, genomes, world_key)`, the key replicated on every device), else None.

    Traceable (use it inside the generation step). Each device runs the one-device program on
    its slice (`jax.shard_map`; the model `params` replicated), so the compiled program is the
    same as on one device, only narrower; the result is gathered back to (N, ...).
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
    sharding, padded = batch_layout(num) if shard else (None, num)
    if sharding is None:
        return evaluate_fn(params, genomes, *extra)
    genomes = pad_rows(genomes, padded)
    spec = jax.sharding.PartitionSpec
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
