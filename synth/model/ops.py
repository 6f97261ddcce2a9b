"""The few math operations the equations need, as a namespace for numpy or CasADi.

Every equation in `synth` takes ``ops`` as an argument, so that one source evaluates on numpy
arrays (sweeps) and on CasADi symbols (NLPs). Use `NUMPY` or `CASADI`.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

NUMPY = SimpleNamespace(
    name="numpy",
    sin=np.sin,
    cos=np.cos,
    sqrt=np.sqrt,
    atan2=np.arctan2,
    fmax=np.maximum,
)


def _casadi() -> SimpleNamespace:
    import casadi as ca

    return SimpleNamespace(
        name="casadi",
        sin=ca.sin,
        cos=ca.cos,
        sqrt=ca.sqrt,
        atan2=ca.atan2,
        fmax=ca.fmax,
    )


class _Lazy(SimpleNamespace):
    """CasADi namespace, imported on first use so that numpy-only callers never load it."""

    def __getattr__(self, item):
        ns = _casadi()
        self.__dict__.update(vars(ns))
        return getattr(ns, item)


CASADI = _Lazy()
