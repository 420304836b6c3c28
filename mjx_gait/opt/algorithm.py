"""The interface every `algorithm:` implements, and the fitness rule all of them rank by.

An :class:`Algorithm` is three pure functions closed over its settings (as optax's
factories), batched over the run's S seeds (and, for per-weight algorithms, W weight
vectors): ``init``, ``ask``, ``tell``. The generation step that drives them, and keeps the
best-so-far, is written once in :mod:`mjx_gait.opt.optimizer`; the registry of names is there too.
docs/design.md ("The optimiser interface") says why this shape.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from mjx_gait.sim import genome

FALL_PENALTY = 1e6
"""Added to the fitness of a fallen gait (see :func:`effective_fitness`)."""


def effective_fitness(fitness, fallen=None):
    """The fitness every optimiser ranks by: NaN becomes +inf, a fallen gait is pushed behind.

    A NaN fitness (a broken rollout) is +inf; a fallen gait gets ``fitness + FALL_PENALTY``
    (1e6, far above any upright Tchebycheff value, |F - m| < ~1e3), so it never beats an
    upright one while fallen gaits keep their order among themselves (docs/design.md).

    Args:
      fitness: raw scalarised fitness, shape (...), minimised.
      fallen: optional bool array broadcastable to ``fitness``; True where the gait fell.

    Returns:
      Effective fitness, shape of ``fitness``; never NaN.
    """
    fitness = jnp.asarray(fitness)
    if fallen is not None:
        fitness = jnp.where(jnp.asarray(fallen), fitness + FALL_PENALTY, fitness)
    return jnp.where(jnp.isnan(fitness), jnp.inf, fitness)


@dataclasses.dataclass(frozen=True, eq=False)
class Problem:
    """The shape of the problem an :class:`Algorithm` is built for (with its own options, not
    the run's whole Config): ``make(problem, *options) -> Algorithm``.

    Attributes:
      seeds: S, independent runs (seeds x gaits in a multi-gait run: one copy per gait).
      weights: (W, M) the weight vectors, columns the M objectives.
      signs: (M,) float32, +1 for a minimised objective, -1 for a maximised one: reported
        objectives times signs are the minimised m.
      space: the robot's genome (:class:`mjx_gait.sim.genome.Space`: box bounds, repair,
        random feasible draws; the ERS-7's by default).
    """

    seeds: int
    weights: np.ndarray
    signs: np.ndarray
    space: genome.Space = dataclasses.field(default_factory=genome.space)

    @property
    def lower(self) -> np.ndarray:
        """(D,) the genes' lower box bounds (genome units)."""
        return self.space.lower

    @property
    def upper(self) -> np.ndarray:
        """(D,) the genes' upper box bounds."""
        return self.space.upper

    @property
    def box(self) -> tuple:
        """(lower, upper, repair): what the operators take."""
        return self.space.lower, self.space.upper, self.space.repair

    @property
    def num_weights(self) -> int:
        return int(np.shape(self.weights)[0])

    @property
    def num_objectives(self) -> int:
        return int(np.shape(self.weights)[1])


class Scores(NamedTuple):
    """What the generation step tells an algorithm about the C candidates of one ask.

    Attributes:
      fx: the scalarised value f(x), minimised, raw (NaN possible, no fall penalty): (S, W, P)
        for a per-weight algorithm (candidate ``w * P + p`` scored on weight vector w only),
        (S, W, C) for a shared one (every candidate on every weight vector).
      fallen: bool (S, C), True where the gait fell.
      objectives: (S, C, M) as reported (default vibration g, velocity mm/s, wsm mm).
    """

    fx: jax.Array
    fallen: jax.Array
    objectives: jax.Array


class Algorithm(NamedTuple):
    """One optimiser on the run's S seeds x W weight vectors.

    Attributes:
      init: ``init(key) -> state``, a pytree (what checkpoint.npz holds), not yet evaluated.
      ask: ``ask(key, state) -> (state, candidates (S, C, 7), pending)``: the genomes to
        evaluate this generation (feasible, genome units) and whatever ``tell`` needs from
        the ask (samples, mating flags, a key; a pytree, may be ``()``). Per-weight
        algorithms order the candidates (S, W, P, 7) flattened, C = W x P.
      tell: ``tell(state, candidates, pending, scores) -> state``.
      shared: False: candidate ``w * P + p`` belongs to weight vector w (one run per
        (seed, weight vector)); True: every candidate of a seed competes for every weight
        vector (NSGA-II, MOEA/D, one population per seed).
    """

    init: Callable[[jax.Array], Any]
    ask: Callable[[jax.Array, Any], tuple]
    tell: Callable[[Any, jax.Array, Any, Scores], Any]
    shared: bool = False


def per_weight(f):
    """``f`` vmapped over the leading (S, W) axes of every argument."""
    return jax.vmap(jax.vmap(f))


def split_runs(key, num_s, num_w):
    """(S, W) keys, one per (seed, weight vector) run, from one key."""
    return jax.random.split(key, num_s * num_w).reshape(num_s, num_w)


def to_runs(x, num_s, num_w):
    """A batched state (S * W, ...) as (S, W, ...) leaves."""
    return jax.tree.map(lambda a: a.reshape((num_s, num_w) + a.shape[1:]), x)
