"""Selection for `steer evolve` (numpy only, pure functions): which worlds a generation is
scored on, the elite archive re-scored on fresh worlds, and the final choice's rule
(docs/closed-loop.md#selection-that-can-see-a-difference).

The archive (`EvolveOptions.reeval_elite` = k > 0) is a side record: the optimiser runs as
without it. Each generation the candidates just scored (one world set each) join the archive's
members, the k best by their running means stay (`admit`), and those k are scored on a fresh
world set and their means updated (`update`): a candidate that was lucky on one world set
regresses toward its true mean as its sets accumulate, the winner's curse of choosing on one
noisy score. Ranked as the final choice is: the fewest falls, then the longest distance.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: World seeds (`evolve.changing_floors`): training adds the generation unless the worlds are
#: common; the archive's fresh worlds add the generation too. Apart from the validation (500)
#: and test (1000) seeds for any generation count below 100_003.
TRAIN_BASE, REEVAL_BASE = 1 * 100_003, 3 * 100_003


def train_seed(generation: int, crn: bool = False) -> int:
    """The training worlds' seed of 0-based `generation`: new worlds every generation (today's
    default) or, with `crn`, generation 0's worlds for every generation."""
    return TRAIN_BASE + (0 if crn else generation)


def reeval_seed(generation: int) -> int:
    """The seed of the archive's fresh worlds in 0-based `generation` (never a training
    seed)."""
    return REEVAL_BASE + generation


class Archive(NamedTuple):
    """k slots of candidates and their running means (static shapes; count 0: an empty slot).

    Attributes:
      genes: (k, D) float32 genomes.
      objectives: (k, 3) running means over the world sets seen: distance mm, fallen share,
        vibration g (the sets' means averaged, each set of equal size).
      counts: (k,) int64, the world sets averaged.
    """

    genes: np.ndarray
    objectives: np.ndarray
    counts: np.ndarray


def empty(k: int, num_genes: int, num_objectives: int = 3) -> Archive:
    """An archive of k empty slots."""
    return Archive(np.zeros((k, num_genes), np.float32),
                   np.zeros((k, num_objectives), np.float64), np.zeros(k, np.int64))


def order(objectives, filled=None) -> np.ndarray:
    """Indices best first by the final choice's rule: the fewest falls (column 1), then the
    longest distance (column 0); rows not `filled` last."""
    obj = np.asarray(objectives, np.float64)
    filled = np.ones(len(obj), bool) if filled is None else np.asarray(filled, bool)
    return np.lexsort((-obj[:, 0], obj[:, 1], ~filled))


def order_under(objectives, max_fallen: float) -> np.ndarray:
    """Indices best first by the rule "as safe as the safest": the rows whose fallen share
    (column 1) is at most `max_fallen` (the safest single gait's on the same worlds) by the
    longest distance (column 0), then the rest by `order`'s rule (fewest falls, farthest)."""
    obj = np.asarray(objectives, np.float64)
    ok = obj[:, 1] <= max_fallen + 1e-12
    rest = order(obj)
    return np.concatenate([np.nonzero(ok)[0][np.argsort(-obj[ok, 0], kind="stable")],
                           rest[~ok[rest]]])


def admit(archive: Archive, genes, objectives) -> Archive:
    """The archive after candidates `genes` (C, D), scored `objectives` (C, 3) on one world
    set, joined it: the k best of members and candidates stay, best first. A candidate equal
    to a member (or to an earlier candidate) is left out, not averaged in: its world set may
    be one the mean already holds (the same call's, or with `crn` every generation's)."""
    genes = np.asarray(genes, np.float32)
    obj = np.asarray(objectives, np.float64)
    g, mean, n = list(archive.genes), list(archive.objectives), list(archive.counts)
    for gene, o in zip(genes, obj):
        if not any(n[i] > 0 and np.array_equal(g[i], gene) for i in range(len(g))):
            g.append(gene)
            mean.append(o)
            n.append(1)
    n = np.asarray(n, np.int64)
    keep = order(np.asarray(mean), n > 0)[:len(archive.counts)]
    return Archive(np.asarray(g, np.float32)[keep], np.asarray(mean, np.float64)[keep], n[keep])


def update(archive: Archive, objectives) -> Archive:
    """The archive after its members were scored `objectives` (k, 3) on one more world set
    (rows of empty slots ignored): running means, counts + 1, re-ordered best first."""
    filled = archive.counts > 0
    n = archive.counts + filled
    total = archive.objectives * archive.counts[:, None] + np.where(
        filled[:, None], np.asarray(objectives, np.float64), 0.0)
    mean = np.where(filled[:, None], total / np.maximum(n, 1)[:, None], 0.0)
    keep = order(mean, filled)
    return Archive(archive.genes[keep], mean[keep], n[keep])


def members(archive: Archive) -> np.ndarray:
    """(m, D) the filled slots' genomes, best first."""
    return archive.genes[archive.counts > 0]


def candidates(final, archive: Archive | None) -> tuple:
    """The final choice's candidates: the final population (P, D), then the archive's members
    not in it. Returns (genes (C, D) float32, source (C,) of "population" / "archive")."""
    final = np.asarray(final, np.float32)
    extra = [] if archive is None else [g for g in members(archive)
                                        if not any(np.array_equal(g, f) for f in final)]
    genes = np.concatenate([final, np.asarray(extra, np.float32).reshape(-1, final.shape[1])])
    return genes, np.array(["population"] * len(final) + ["archive"] * len(extra))


def record(archive: Archive, names) -> list:
    """supervisor.json's archive: one dict per filled slot, best first (genes, running means
    under the objectives' `names`, world sets seen)."""
    return [{"genes": archive.genes[i].tolist(),
             **{k: float(v) for k, v in zip(names, archive.objectives[i])},
             "world_sets": int(archive.counts[i])}
            for i in range(len(archive.counts)) if archive.counts[i] > 0]
