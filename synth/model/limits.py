"""The caps on what one run may cost, checked before the work starts. Each is the same for the CLI, the Python API
and the studio (which has lower caps of its own for a shared server: :class:`synth.app.serve.app.Limits`).

A file past a *model* cap (more phalanges than :data:`MAX_PHALANGES`, more contact situations than
:data:`MAX_CONTACTS`) is bad input: :class:`synth.InputError`, exit 2. A valid file whose *work* would pass a cost
cap (:data:`ROBUST_CELLS`, :data:`NLP_ROWS`, :data:`CATALOGUE_NODES`) stops before it starts (the catalogue search:
when it meets its cap) with :class:`synth.model.errors.CapReached`, exit 1, naming the cap it met.

The costs that grow with the number of phalanges n:

- the κ box of n phalanges: at most ``synth.analysis.isotropy.GRID_MAX`` situations on its grid, else a Sobol sample
  of fixed size (bounded for any n);
- ``synth robust``: every sample and every corner of the tolerance box at each joint configuration of the range
  grid (2^(n−1) configurations at least), for each of the n − 1 four-bar stages: :data:`ROBUST_CELLS`;
- the cascade NLP of ``synth design``: rows of constraints at the targets, the closing paths and the range grid
  (with a palm and no cylinder target, 6^(n−1) configurations): :data:`NLP_ROWS`;
- a catalogue search of n phalanges: the nodes of its branch and bound: :data:`CATALOGUE_NODES`.
"""
from __future__ import annotations

import math

MAX_PHALANGES = 12
"""Phalanges of a finger or requirements file. Beyond, the range grids alone (2^(n−1) joint configurations)
outgrow a workstation; a real finger has 2 to 4."""

MAX_CONTACTS = 500
"""[[contacts]] and [[objects]] of a finger file together, or [[targets]] of a requirements file (each costs a
closing sequence, a clearance check and a drawing)."""

MAX_SAMPLES = 1_000_000
"""``synth robust --samples``: the most Monte Carlo samples (the least is :data:`MIN_SAMPLES`)."""

MIN_SAMPLES = 16
"""``synth robust --samples``: the fewest samples that give a spread and a probability."""

ROBUST_CELLS = 50_000_000
"""``synth robust`` of n phalanges: (samples + corners) × range-grid configurations × four-bar stages, about the
float64 values of one of its arrays (50 M: 400 MB)."""

NLP_ROWS = 200_000
"""``synth design`` of n phalanges: the constraint rows of its NLP (the cascade NLP of 8 phalanges with a palm has
over 1.6 M and takes minutes to build)."""

CATALOGUE_NODES = 5_000
"""Nodes of a catalogue search's branch and bound (each an IPOPT solve); the shipped 3-phalanx catalogue design
needs under 200."""


def grid_rows(joints: int, points: int) -> int:
    """Configurations of ``synth.model.finger.range_grid`` over ``joints`` joints at about ``points`` points, without
    building it."""
    if joints <= 0:
        return 1
    per = max(2, int(round(points ** (1 / joints))))
    return per ** joints


def check_phalanges(n: int, field: str) -> None:
    """InputError unless 2 ≤ n ≤ :data:`MAX_PHALANGES`."""
    from .errors import InputError

    if n > MAX_PHALANGES:
        raise InputError(field, f"{n} phalanges", f"is more than synth models ({MAX_PHALANGES}, synth.model.limits."
                         "MAX_PHALANGES): the range grids grow as 2^(n-1)", f"give at most {MAX_PHALANGES} values")


def check_contacts(count: int, field: str, cap: int = MAX_CONTACTS) -> None:
    """InputError when a file lists more than ``cap`` contact situations (or targets) together."""
    from .errors import InputError

    if count > cap:
        raise InputError(field, f"{count} tables", f"is more than {cap} contact situations and objects together "
                         "(synth.model.limits.MAX_CONTACTS)", "keep the ones that matter; each costs a closing sequence, a "
                         "clearance check and a drawing")


def check_cost(cap: str, value: int | float, what: str, fix: str) -> None:
    """CapReached when ``value`` is over the cap named ``cap`` (a constant of this module)."""
    from .errors import CapReached

    limit = globals()[cap]
    if value > limit:
        raise CapReached(cap, int(value) if math.isfinite(value) else value, limit, what, fix)
