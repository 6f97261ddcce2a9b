"""Solvers: closed forms, CasADi/IPOPT NLPs, cvxpy convex programs, the μ* surrogate.

Every solver returns a :class:`SolveResult`; none re-derives an equation.
"""
from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass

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
    starts: int = 1  # multi-start runs behind this result
    epigraph: float | None = None  # t of a max-type objective: the worst margin or error at x
    duals: tuple | None = None  # IPOPT's (z, λ_x, λ_g) at x, to warm-start a nearby solve


def ipopt_stats(solver) -> dict:
    """``solver.stats()`` of a CasADi nlpsol after a call; raise KeyboardInterrupt if Ctrl-C stopped it.

    CasADi catches the interrupt inside IPOPT and returns with status NonIpopt_Exception_Thrown (or
    User_Requested_Stop when it lands in a Python callback; synth sets none), so without this a Ctrl-C
    only ends one start of a multi-start solve and the command runs on.
    """
    st = solver.stats()
    if st.get("return_status") in ("NonIpopt_Exception_Thrown", "User_Requested_Stop"):
        raise KeyboardInterrupt
    return st


@contextlib.contextmanager
def quiet_stdout():
    """HiGHS prints a banner on file descriptor 1; keep stdout clean for --json."""
    fd = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(fd, 1)
        os.close(fd)
