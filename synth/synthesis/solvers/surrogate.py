"""A smooth surrogate of μ* for the NLPs: a CasADi B-spline through μ* precomputed on a grid.

μ* (eq. 17) is an area fraction with no useful derivative, so the NLP maximises (or bounds) a
B-spline interpolant of it over the free parameters instead, and the result is re-checked with the
exact μ*. Grids are built with the circle quadrature (the μ* every command reports), up to three free
parameters.
"""
from __future__ import annotations

import itertools

import numpy as np

from ...analysis.stability import mu_star_circles_batch
from ...model.errors import InputError, SynthError
from ..requirements import Requirements

MAX_DIMS = 3
BATCH = 128  # designs whose μ* the circles compute in one array pass


def points_per_axis(n_free: int) -> int:
    """Grid points per free parameter of the μ* surrogate (1, 2 or 3 free parameters)."""
    return {1: 41, 2: 25, 3: 11}[n_free]


class MuStarSurrogate:
    """μ~(x) ≈ μ*(design(x)) on the box of the free parameters (SI)."""

    def __init__(self, req: Requirements, progress=None):
        names = req.free_names()
        if not 1 <= len(names) <= MAX_DIMS:
            raise InputError("objective", req.objective,
                             f"a μ* surrogate needs 1 to {MAX_DIMS} free parameters, this problem has {len(names)}",
                             "fix some parameters")
        lo, hi = req.bounds()
        n = points_per_axis(len(names))
        self.axes = [np.linspace(a, b, n) for a, b in zip(lo, hi)]
        vals = np.zeros([n] * len(names))
        cells = list(itertools.product(range(n), repeat=len(names)))
        for start in range(0, len(cells), BATCH):  # μ* by the circles, a batch of designs at a time
            designs, where = [], []
            for idx in cells[start:start + BATCH]:
                try:
                    designs.append(req.design(np.array([ax[i] for ax, i in zip(self.axes, idx)])))
                    where.append(idx)
                except SynthError:
                    vals[idx] = 0.0  # cannot be built there (e.g. the linkage does not close)
            for idx, v in zip(where, mu_star_circles_batch(designs)):
                vals[idx] = v
            if progress:
                progress(min(start + BATCH, len(cells)), len(cells))
        self.values = vals
        import casadi as ca

        self.f = ca.interpolant("mu_star", "bspline", self.axes, vals.ravel(order="F"))
        i = np.unravel_index(np.argmax(vals), vals.shape)
        self.best_x = np.array([ax[j] for ax, j in zip(self.axes, i)])

    def __call__(self, x):
        return self.f(x)
