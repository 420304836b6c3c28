"""The gait families of the Hopf CPG: the phase relations of the four legs and the duty factor.

A gait is the network's coupling pattern and its stance share, nothing else: every gait is
driven by the same 7 genes (amplitudes, knee values, offsets, swing frequency w_sw; see
:mod:`mjx_gait.sim.cpg`). Sources and the measured lock of each gait: docs/gaits.md.

``phases[i]``: lift-off phase of leg i (LF, RF, LH, RH), in periods behind LF's lift-off.
``duty``: the stance share of a period (beta). The swing lasts pi / w_sw in every gait; the
stance pi / w_st with w_st = w_sw (1 - duty) / duty, so the period is pi / (w_sw (1 - duty)):
4 pi / w_sw at duty 0.75, 2 pi / w_sw at 0.5.

======  =====================  =====  ==========================================================
gait    phases (LF, RF, LH, RH) duty  support pattern
======  =====================  =====  ==========================================================
crawl   0, 1/2, 3/4, 1/4        0.75  lateral sequence, one leg in swing at a time (the paper's)
walk    0, 1/2, 3/4, 1/4        0.65  the same sequence with 2- and 3-leg support alternating
trot    0, 1/2, 1/2, 0          0.5   diagonal pairs (LF+RH, RF+LH) in phase
pace    0, 1/2, 0, 1/2          0.5   lateral pairs (LF+LH, RF+RH) in phase
bound   0, 0, 1/2, 1/2          0.5   fore pair and hind pair in phase
======  =====================  =====  ==========================================================

Every pattern is invariant under a permutation of the legs that shifts every phase by the
same amount (crawl and walk: LF -> RH -> RF -> LH, +1/4; the pair gaits: swapping the two
pairs, +1/2, and swapping the legs within each pair, +0), so the coupled network's locked
solution has exactly these time lags whatever the oscillator's waveform (tests/test_gaits.py
measures them).
"""

from __future__ import annotations

from typing import NamedTuple


class Gait(NamedTuple):
    """One gait family: ``phases`` (4,) lift-off lags behind LF in periods, legs (LF, RF, LH,
    RH); ``duty`` the stance share of a period, in (0, 1)."""

    phases: tuple
    duty: float


TABLE = {
    "crawl": Gait((0.0, 0.5, 0.75, 0.25), 0.75),
    "walk": Gait((0.0, 0.5, 0.75, 0.25), 0.65),
    "trot": Gait((0.0, 0.5, 0.5, 0.0), 0.5),
    "pace": Gait((0.0, 0.5, 0.0, 0.5), 0.5),
    "bound": Gait((0.0, 0.0, 0.5, 0.5), 0.5),
}
"""Gait name -> :class:`Gait`; the order is the order of ``cpg.gait`` choices."""

NAMES = tuple(TABLE)
DEFAULT = "crawl"


def check(names) -> tuple:
    """``names`` (a gait name or a list of them) as a tuple of distinct known names.

    Raises:
      ValueError: "gait: ..." naming what is wrong (an unknown name, a repeat, an empty list).
    """
    if isinstance(names, str):
        names = (names,)
    if not isinstance(names, (list, tuple)) or not names:
        raise ValueError(f"gait: must be one of {', '.join(NAMES)} or a non-empty list of "
                         f"them, got {names!r}")
    for n in names:
        if n not in TABLE:
            raise ValueError(f"gait: must be one of {', '.join(NAMES)}, got {n!r}")
    if len(set(names)) != len(names):
        raise ValueError(f"gait: lists a gait twice, got {list(names)!r}")
    return tuple(names)
