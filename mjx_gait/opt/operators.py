"""Variation operators of the real-coded GAs: tournament, SBX, polynomial mutation, repair.

Shared by :mod:`mjx_gait.opt.ga`, :mod:`mjx_gait.opt.nsga2` and :mod:`mjx_gait.opt.moead`. The operators
follow Deb's NSGA-II C code (``realcross``, ``real_mutate_ind``, ``tournament``); the
distribution indices, which the paper does not give, default to 20. Sizes (population, number
of selections) are static Python ints; the numbers in :class:`GAParams` may be traced, so every
operator jits and vmaps over seeds, weight vectors and hyper-parameters alike.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from mjx_gait.sim import genome
from mjx_gait.opt.algorithm import effective_fitness
from mjx_gait.opt.options import GAOptions

# Parents closer than this (in gene units) are equal for SBX, as in the NSGA-II code.
_SBX_EPS = 1e-14


class GAParams(NamedTuple):
    """Numeric GA hyper-parameters; each may be a traced scalar (or batched under vmap).

    Attributes:
      crossover_prob: probability that a pair of parents is crossed (SBX).
      mutation_prob: per-gene probability of polynomial mutation.
      eta_c: SBX distribution index (larger: children nearer their parents).
      eta_m: polynomial-mutation distribution index.
    """

    crossover_prob: float = GAOptions.crossover_prob  # the config's defaults (ga:)
    mutation_prob: float = GAOptions.mutation_prob
    eta_c: float = GAOptions.eta_c
    eta_m: float = GAOptions.eta_m


def params_of(options: GAOptions) -> GAParams:
    """The operator settings of the config's ``ga:`` section."""
    return GAParams(options.crossover_prob, options.mutation_prob, options.eta_c, options.eta_m)


def tournament_select(key, fitness, n, size=2):
    """Tournament selection (minimising), NSGA-II style: contestants drawn without repeats.

    Each random permutation of the population is cut into ``P // size`` tournaments of
    distinct individuals; as many permutations as needed give ``n`` tournaments. So with
    ``n = P`` and ``size = 2`` every individual enters exactly two tournaments: the best is
    picked exactly twice and the worst never. Ties go to a random contestant.

    Args:
      key: a ``jax.random`` key.
      fitness: fitness, shape (P,), minimised; NaN counts as +inf.
      n: number of winners (static Python int).
      size: contestants per tournament (static Python int, ``1 <= size <= P``).

    Returns:
      Indices of the winners into ``fitness``, int32 shape (n,).
    """
    num = fitness.shape[0]
    if not 1 <= size <= num:
        raise ValueError(f"tournament size must be in [1, {num}], got {size}")
    per_perm = num // size
    num_perms = -(-n // per_perm)
    keys = jax.random.split(key, num_perms)
    perms = jax.vmap(lambda k: jax.random.permutation(k, num))(keys)
    contestants = perms[:, :per_perm * size].reshape(-1, size)[:n]
    fit = effective_fitness(fitness)[contestants]
    winner = jnp.argmin(fit, axis=1)
    return jnp.take_along_axis(contestants, winner[:, None], axis=1)[:, 0].astype(jnp.int32)


def _sbx_betaq(rand, alpha, eta):
    """Inverse CDF of the bounded SBX spread factor (NSGA-II ``realcross``)."""
    expo = 1.0 / (eta + 1.0)
    low = jnp.power(rand * alpha, expo)
    high = jnp.power(1.0 / (2.0 - rand * alpha), expo)
    return jnp.where(rand <= 1.0 / alpha, low, high)


def sbx_crossover(key, a, b, lower, upper, eta, prob):
    """Bounded simulated binary crossover (Deb & Agrawal), as in NSGA-II's ``realcross``.

    Pair ``i`` is ``(a[i], b[i])``. With probability ``prob`` a pair is crossed; then each gene
    is crossed with probability 0.5, otherwise copied. A crossed gene with parents
    ``y1 <= y2`` draws one uniform number and from it two spread factors, one per side, each
    from the SBX distribution truncated so that the child stays in its bound; the children are
    ``0.5 (y1 + y2) -+ 0.5 betaq (y2 - y1)``, clipped to the bounds, and given to ``a`` and
    ``b`` in random order. Far from the bounds both spread factors are equal, so the children
    keep the parents' mean and ``beta = |c_a - c_b| / |a - b|`` follows the SBX density.
    Genes with ``|a - b| < 1e-14`` are copied. Parents on a bound give finite children.

    Args:
      key: a ``jax.random`` key.
      a: first parents, shape (P, D), inside ``[lower, upper]``.
      b: second parents, shape (P, D), inside ``[lower, upper]``.
      lower: lower bounds, shape (D,).
      upper: upper bounds, shape (D,).
      eta: distribution index eta_c (scalar, may be traced), > 0.
      prob: per-pair crossover probability (scalar, may be traced).

    Returns:
      ``(child_a, child_b)``, each shape (P, D), inside ``[lower, upper]``.
    """
    a = jnp.asarray(a)
    b = jnp.asarray(b)
    lower = jnp.asarray(lower, a.dtype)
    upper = jnp.asarray(upper, a.dtype)
    eta = jnp.asarray(eta, a.dtype)
    # One draw for all four uniforms (pair, gene, spread, swap): cheaper to compile.
    u = jax.random.uniform(key, (4,) + a.shape, a.dtype)
    do_pair = u[0, :, :1] < prob
    do_gene = u[1] < 0.5
    rand = u[2]
    swap = u[3] < 0.5

    y1 = jnp.minimum(a, b)
    y2 = jnp.maximum(a, b)
    diff = y2 - y1
    differ = diff >= _SBX_EPS
    safe_diff = jnp.where(differ, diff, 1.0)
    # Spread factor at which a child would reach its bound; >= 1 for parents in the bounds.
    beta_lo = 1.0 + 2.0 * jnp.maximum(y1 - lower, 0.0) / safe_diff
    beta_hi = 1.0 + 2.0 * jnp.maximum(upper - y2, 0.0) / safe_diff
    alpha_lo = 2.0 - jnp.power(beta_lo, -(eta + 1.0))
    alpha_hi = 2.0 - jnp.power(beta_hi, -(eta + 1.0))
    mid = 0.5 * (y1 + y2)
    c1 = mid - 0.5 * _sbx_betaq(rand, alpha_lo, eta) * diff
    c2 = mid + 0.5 * _sbx_betaq(rand, alpha_hi, eta) * diff
    c1 = jnp.clip(c1, lower, upper)
    c2 = jnp.clip(c2, lower, upper)

    crossed = do_pair & do_gene & differ
    child_a = jnp.where(crossed, jnp.where(swap, c2, c1), a)
    child_b = jnp.where(crossed, jnp.where(swap, c1, c2), b)
    return child_a, child_b


def polynomial_mutation(key, x, lower, upper, eta, prob):
    """Bounded polynomial mutation (Deb), as in NSGA-II's ``real_mutate_ind``.

    Each gene mutates with probability ``prob``: with ``u`` uniform and
    ``d1 = (x - lower) / (upper - lower)``, ``d2 = (upper - x) / (upper - lower)``,

        u <= 0.5:  dq = (2u + (1 - 2u)(1 - d1)^(eta+1))^(1/(eta+1)) - 1
        u >  0.5:  dq = 1 - (2(1 - u) + 2(u - 0.5)(1 - d2)^(eta+1))^(1/(eta+1))

    and ``x' = x + dq (upper - lower)``, clipped. The bounds make the perturbation shrink
    towards a near bound, so the result is always inside; a gene exactly on a bound stays there
    when ``u`` points outwards.

    Args:
      key: a ``jax.random`` key.
      x: individuals, shape (P, D), inside ``[lower, upper]``.
      lower: lower bounds, shape (D,).
      upper: upper bounds, shape (D,).
      eta: distribution index eta_m (scalar, may be traced), >= 0.
      prob: per-gene mutation probability (scalar, may be traced).

    Returns:
      Mutated individuals, shape (P, D), inside ``[lower, upper]``.
    """
    x = jnp.asarray(x)
    lower = jnp.asarray(lower, x.dtype)
    upper = jnp.asarray(upper, x.dtype)
    eta = jnp.asarray(eta, x.dtype)
    draws = jax.random.uniform(key, (2,) + x.shape, x.dtype)
    do = draws[0] < prob
    u = draws[1]

    span = upper - lower
    safe_span = jnp.where(span > 0, span, 1.0)
    y = jnp.clip(x, lower, upper)
    # 1 - d1 and 1 - d2, clipped: under jit the division may round d2 = 1 to 1 + 1 ulp, and a
    # negative base of the fractional power would give NaN.
    xy_lo = jnp.clip(1.0 - (y - lower) / safe_span, 0.0, 1.0)
    xy_hi = jnp.clip(1.0 - (upper - y) / safe_span, 0.0, 1.0)
    expo = 1.0 / (eta + 1.0)
    val_lo = 2.0 * u + (1.0 - 2.0 * u) * jnp.power(xy_lo, eta + 1.0)
    val_hi = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * jnp.power(xy_hi, eta + 1.0)
    dq = jnp.where(u <= 0.5, jnp.power(jnp.maximum(val_lo, 0.0), expo) - 1.0,
                   1.0 - jnp.power(jnp.maximum(val_hi, 0.0), expo))
    mutated = jnp.clip(y + dq * span, lower, upper)
    return jnp.where(do, mutated, x)


def finish(key, children, params, lower, upper, repair_fn=genome.repair):
    """Polynomial mutation of crossed children (N, D), then clip to the box and ``repair_fn``.

    Returns:
      Feasible children, shape (N, D).
    """
    children = polynomial_mutation(key, children, lower, upper, params.eta_m,
                                   params.mutation_prob)
    return repair_fn(genome.clip(children, lower, upper))


def breed(key, pop, fitness, params, lower, upper, repair_fn=genome.repair):
    """P children of the population ``pop`` (P, D) ranked by ``fitness`` (P,), minimised:
    P parents by binary tournament, paired in order (ceil(P/2) pairs; the last child is
    dropped for odd P), SBX, then :func:`finish`.

    Returns:
      Children, shape (P, D), feasible.
    """
    num = pop.shape[0]
    num_pairs = (num + 1) // 2
    k_sel, k_cx, k_mut = jax.random.split(key, 3)
    parents = pop[tournament_select(k_sel, fitness, 2 * num_pairs, size=2)]
    child_a, child_b = sbx_crossover(
        k_cx, parents[:num_pairs], parents[num_pairs:], lower, upper,
        params.eta_c, params.crossover_prob)
    children = jnp.concatenate([child_a, child_b])[:num]
    return finish(k_mut, children, params, lower, upper, repair_fn)
