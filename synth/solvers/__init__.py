"""Solvers: closed forms, CasADi/IPOPT NLPs, cvxpy convex programs, the μ* surrogate.

Every solver returns a :class:`SolveResult`; none re-derives an equation.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SolveResult:
    """What a solver found, before verification. ``x`` is the free vector in SI."""

    solver: str
    success: bool
    status: str
    x: np.ndarray
    objective: float | None = None
    n_iter: int = 0
    wall_time_s: float = 0.0
    max_violation: float = 0.0
    message: str = ""
    extra: dict = field(default_factory=dict)
