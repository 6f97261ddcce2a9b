"""Parameter specs in requirement files: a value, ``"free"``, ``{min, max, start}``, ``{same_as, times}``,
``{catalogue, min, max}`` (standard parts) or ``{min, max, step}`` (a discrete parameter)."""
from __future__ import annotations

import difflib
import math
from pathlib import Path

import numpy as np

from ..model import units
from ..model.errors import CatalogueError, InputError
from ..synthesis.requirements import Fixed, Free, FromCatalogue, Tie, check_bounds, check_sign
from . import catalogues
from .toml import Section

_FREE_DEFAULTS = {"length": (1e-3, 0.5), "ratio": (0.01, 5.0), "angle": (-math.pi, math.pi),
                  "stiffness": (0.0, 10.0), "torque": (1e-3, 100.0)}


def _value(v, kind: str, field: str) -> float:
    if kind == "ratio":
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(field, v, "must be a plain finite number (a ratio has no unit)", "write it like 0.3")
        return float(v)
    return units.parse(v, kind, field)


def parse_catalogue_spec(s: "Section", kind: str, field: str, base: Path | None):
    """{catalogue = "name or path", min = ..., max = ...}: the catalogue's parts within the bounds. A path is
    read relative to ``base``; with ``base`` None (text with no directory) only shipped catalogues are allowed."""

    ref = s.raw("catalogue")
    lo, hi = s.raw("min", None), s.raw("max", None)
    s.done()
    if base is None and ref not in catalogues.SHIPPED:
        raise InputError(f"{field}.catalogue", ref, "is not a shipped catalogue, and text sent here cannot name a file",
                         f"use one of {', '.join(catalogues.SHIPPED)}, or run synth design on the file locally")
    try:
        cat = catalogues.load(ref, base)
    except CatalogueError as e:
        if e.field != "catalogue":  # a bad row or column of the file: its own field
            raise
        near = difflib.get_close_matches(str(ref), catalogues.SHIPPED, 1)
        raise CatalogueError(f"{field}.catalogue", ref, e.problem,
                             f"did you mean {near[0]!r}?" if near else e.fix) from None
    col = cat.column("stiffness" if kind == "stiffness" else kind)
    vals = cat.columns[col]
    keep = np.ones(len(vals), bool)
    if lo is not None:
        keep &= vals >= _value(lo, kind, f"{field}.min") * (1 - 1e-12)
    if hi is not None:
        keep &= vals <= _value(hi, kind, f"{field}.max") * (1 + 1e-12)
    if not keep.any():
        raise CatalogueError(f"{field}", ref, f"has no part within [{lo}, {hi}] (its parts span "
                             f"{vals.min():.4g} .. {vals.max():.4g} SI)", "widen the bounds or use another catalogue")
    sub = cat.subset(keep)
    limit = tuple(sub.columns["max_deflection"]) if "max_deflection" in sub.columns else None
    return FromCatalogue(cat.name, sub.parts, tuple(float(v) for v in sub.columns[col]), limit)


def parse_step_spec(s: "Section", kind: str, field: str):
    """{min = ..., max = ..., step = ...}: a discrete parameter, e.g. psi in whole degrees."""
    lo = _value(s.raw("min"), kind, f"{field}.min")
    hi = _value(s.raw("max"), kind, f"{field}.max")
    step = _value(s.raw("step"), kind, f"{field}.step")
    s.done()
    check_sign(kind, lo, f"{field}.min", s.data["min"])
    if step <= 0 or lo >= hi:
        raise InputError(f"{field}.step", s.data["step"], "needs step > 0 and min < max", "e.g. step = \"1 deg\"")
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    if n > 100000:
        raise InputError(f"{field}.step", s.data["step"], f"gives {n} values", "use a coarser step")
    vals = tuple(float(lo + i * step) for i in range(n))
    label = (lambda v: f"{math.degrees(v):.6g} deg") if kind == "angle" else (lambda v: f"{v:.6g}")
    return FromCatalogue(f"step {s.data['step']}", tuple(label(v) for v in vals), vals)


def parse_spec(raw, kind: str, field: str, base: Path | None = None, min_length: float | None = None):
    """One parameter spec. ``min_length`` [m]: the lower bound of a free length that gives no min."""
    defaults = _FREE_DEFAULTS[kind] if kind != "length" or min_length is None else (min_length, _FREE_DEFAULTS[kind][1])
    if isinstance(raw, str) and raw.strip() == "free":
        return Free(*defaults)
    if not isinstance(raw, dict):
        x = _value(raw, kind, field)
        check_sign(kind, x, field, raw)
        return Fixed(x)
    s = Section(raw, field)
    if s.has("catalogue"):
        return parse_catalogue_spec(s, kind, field, base)
    if s.has("step"):
        return parse_step_spec(s, kind, field)
    if s.has("same_as"):
        other = s.raw("same_as")
        if not isinstance(other, str):
            raise InputError(f"{field}.same_as", other, "must name another parameter", 'write it like same_as = "crank_length"')
        times = s.number("times", 1.0, 1e-9, 1e9)
        s.done()
        return Tie(other, times)
    lo_d, hi_d = defaults
    lo = s.raw("min", None)
    hi = s.raw("max", None)
    st = s.raw("start", None)
    s.done()
    lo = lo_d if lo is None else _value(lo, kind, f"{field}.min")
    hi = hi_d if hi is None else _value(hi, kind, f"{field}.max")
    check_sign(kind, lo, f"{field}.min", raw.get("min", lo))
    check_sign(kind, hi, f"{field}.max", raw.get("max", hi))
    start = None if st is None else _value(st, kind, f"{field}.start")
    check_bounds(field, lo, hi, start, shown=(raw.get("min", lo), raw.get("max", hi)))
    return Free(lo, hi, start)
