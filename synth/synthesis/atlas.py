"""`synth atlas`: sweep one or two design parameters of a finger file and map a metric (Figs. 7–8).

The sweep runs row by row on a ``concurrent.futures`` executor: a local process pool by default,
or a dask.distributed cluster (its ``Client.get_executor()``), which is the same interface.
"""
from __future__ import annotations

import math
import os
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..analysis.ejection import ejection_report
from ..analysis.isotropy import kappa_stats
from ..analysis.stability import mu_star, mu_star_circles, mu_star_circles_batch
from ..model import units
from ..model.design import Design
from ..model.errors import InputError, SynthError
from ..model.parameters import BY_NAME, PARAMETERS, RELATIVE

# name -> unit kind of the values on the command line ("ratio" = plain number)
VARY = {name: "ratio" for name in RELATIVE} | {p.name: p.kind for p in PARAMETERS if p.name != "pulley_ratio"}
METRICS = ("mu_star", "closing_ejection_free", "kappa_max", "kappa_min", "kappa_mean", "negative_force_fraction",
           "isotropy_error", "f1", "f2")
CHUNK = 256  # designs per task: enough to batch, small enough to balance the workers and show progress


@dataclass(frozen=True)
class Axis:
    """One swept parameter: its ``--vary`` name and its values (SI, or a plain ratio)."""

    name: str
    values: np.ndarray

    @classmethod
    def parse(cls, text: str) -> "Axis":
        """NAME=LOW:HIGH:N, e.g. r2/r1=0.05:0.95:91 or crank_length=20mm:60mm:41."""
        if "=" not in text:
            raise InputError("--vary", text, "must be NAME=LOW:HIGH:N", "e.g. --vary r2/r1=0.05:0.95:91")
        name, spec = text.split("=", 1)
        name = name.strip()
        if name not in VARY:
            raise InputError("--vary", name, "is not a parameter the atlas can vary", "use one of " + ", ".join(VARY))
        parts = spec.split(":")
        if len(parts) != 3:
            raise InputError("--vary", text, "must be NAME=LOW:HIGH:N", "e.g. --vary l2/l1=0.3:2:86")
        kind = VARY[name]
        if kind != "ratio":
            lo, hi = (units.parse(p, kind, f"--vary {name}") for p in parts[:2])  # says when a unit is missing
        try:
            if kind == "ratio":
                lo, hi = (float(p) for p in parts[:2])
            n = int(parts[2])
        except ValueError:
            raise InputError("--vary", text, "has a bad number", "write LOW:HIGH:N with N a whole number") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi or n < 2:
            raise InputError("--vary", text, "needs LOW < HIGH and N >= 2", "e.g. --vary r2/r1=0.05:0.95:91")
        return cls(name, np.linspace(lo, hi, n))


def _target(name: str):
    """(the parameter an axis sets, its reference parameter or None)."""
    target, ref = RELATIVE.get(name, (name, None))
    return BY_NAME[target], (BY_NAME[ref] if ref else None)


def check_axis(d: Design, name: str) -> None:
    """InputError unless parameter `name` can be swept on design `d` (e.g. a linkage length on a tendon finger)."""
    p = _target(name)[0]
    if not p.applies_to(d.transmission.kind):
        raise InputError("--vary", name, f"is a {p.transmission} parameter but the finger has a {d.transmission.kind}",
                         "vary a parameter of this finger")


def apply(d: Design, name: str, value: float) -> Design:
    """The design with one parameter set (a relative axis scales against its reference, e.g. l1)."""
    check_axis(d, name)
    p, ref = _target(name)
    return p.set(d, value * ref.get(d) if ref else value)


def current_value(d: Design, name: str) -> float:
    """The value of swept parameter `name` in design `d` (SI, or a ratio); NaN if it does not apply."""
    p, ref = _target(name)
    if not p.applies_to(d.transmission.kind):
        return math.nan
    return p.get(d) / ref.get(d) if ref else p.get(d)


def evaluate(d: Design, metric: str, contact, box, resolution: int | None) -> float:
    """One metric of one design; NaN where the design cannot be built or the metric is undefined.
    μ* is by quadrature over the circles |OP| = d (±1e-4), or on the grid when `resolution` is given."""
    if metric == "mu_star":
        return mu_star_circles(d) if resolution is None else mu_star(d, resolution).mu_star
    if metric == "closing_ejection_free":
        return float(ejection_report(d).closing_ejection_free)
    if metric.startswith("kappa") or metric == "negative_force_fraction":
        s = kappa_stats(d, box)
        v = {"kappa_max": s.max, "kappa_min": s.min, "kappa_mean": s.mean,
             "negative_force_fraction": s.negative_force_fraction}[metric]
        return math.nan if v is None else v
    f1, f2 = (float(f) for f in d.forces(contact.k1, contact.k2, contact.theta2))
    return {"isotropy_error": f1 - f2, "f1": f1, "f2": f2}[metric]


def _chunk(args) -> list[float]:
    """The metric at a list of (x, y) points; μ* of the buildable designs in one batch."""
    design, axes, metric, contact, box, resolution, points = args
    designs = []
    for x, y in points:
        try:
            d = apply(design, axes[0].name, x)
            designs.append(d if y is None else apply(d, axes[1].name, y))
        except SynthError:
            designs.append(None)
    ok = [i for i, d in enumerate(designs) if d is not None]
    out = [math.nan] * len(points)
    if metric == "mu_star" and resolution is None:
        try:
            values = list(mu_star_circles_batch([designs[i] for i in ok]))
        except SynthError:  # one design in the batch is at fault: find it
            values = [_safe(designs[i], metric, contact, box, resolution) for i in ok]
    else:
        values = [_safe(designs[i], metric, contact, box, resolution) for i in ok]
    for i, v in zip(ok, values):
        out[i] = float(v)
    return out


def _safe(d, metric, contact, box, resolution) -> float:
    try:
        return evaluate(d, metric, contact, box, resolution)
    except SynthError:
        return math.nan


def sweep(inp, axes: list[Axis], metric: str, executor: Executor | None = None, progress=None,
          resolution: int | None = None) -> np.ndarray:
    """Z[i, j] = metric at (axes[0][j], axes[1][i]) (one row for a single axis)."""
    if metric not in METRICS:
        raise InputError("--metric", metric, "is not a metric", "use one of " + ", ".join(METRICS))
    for a in axes:
        check_axis(inp.design, a.name)
    if (metric.startswith("kappa") or metric == "negative_force_fraction") and inp.box is None:
        raise InputError("--metric", metric, "needs a kappa box, and the default box (15) lies where this linkage "
                         "cannot close", "add a [kappa_box] within its assemblable arcs to the file")
    contact = inp.contacts[0] if inp.contacts else None
    if metric in ("isotropy_error", "f1", "f2") and contact is None:
        raise InputError("--metric", metric, "needs a contact situation", "add a [[contacts]] table to the file")
    if metric == "mu_star" and not inp.design.finger.limited and (
            inp.design.spring.ks > 0 or any(a.name == "spring_stiffness" and a.values.max() > 0 for a in axes)):
        raise InputError("--vary", "spring_stiffness", "sweeps a spring on a finger without joint limits, where mu* "
                         "is not defined (T2 is not periodic)", "give theta2_min and theta2_max in the file")
    ys = [None] if len(axes) == 1 else list(axes[1].values)
    points = [(x, y) for y in ys for x in axes[0].values]
    size = max(1, min(CHUNK, -(-len(points) // (8 * (os.cpu_count() or 1)))))
    chunks = [points[i:i + size] for i in range(0, len(points), size)]
    tasks = [(inp.design, axes, metric, contact, inp.box, resolution, c) for c in chunks]
    own = executor is None
    if own and metric == "mu_star" and resolution is None:
        import scipy.special  # noqa: F401  (0.3 s: once here, not in every forked worker)
    ex = executor or ProcessPoolExecutor(max_workers=os.cpu_count() or 1, initializer=worker_init)
    done = False
    try:
        futures = [ex.submit(_chunk, t) for t in tasks]
        out = []
        for fu in futures:
            out += fu.result()
            if progress:
                progress(len(out), len(points))
        done = True
    finally:
        if own:
            if not done:  # interrupted or failed: stop now, not after the rest of the sweep
                for p in list(getattr(ex, "_processes", {}).values()):
                    p.kill()
            ex.shutdown(wait=done, cancel_futures=not done)
    return np.array(out).reshape(len(ys), len(axes[0].values))


def worker_init() -> None:
    """Workers leave Ctrl-C to the parent, and die with it (Linux: PR_SET_PDEATHSIG)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # not Linux: workers still exit when the pool is shut down
        pass
