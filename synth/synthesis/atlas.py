"""`synth atlas`: sweep one or two design parameters of a finger file and map a metric (Figs. 7–8).

The sweep runs row by row on a ``concurrent.futures`` executor: a local process pool by default,
or a dask.distributed cluster (its ``Client.get_executor()``), which is the same interface.
"""
from __future__ import annotations

import math
import os
import time
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np

from ..analysis.closing import closing, drive
from ..analysis.ejection import ejection_report
from ..analysis.isotropy import kappa_stats
from ..analysis.stability import mu_star, mu_star_circles, mu_star_circles_batch
from ..model import units
from ..model.design import Design
from ..model.errors import InputError, SynthError
from ..model.parameters import BY_NAME, PARAMETERS, RELATIVE, lookup, parameters

# name -> unit kind of the values on the command line ("ratio" = plain number), 2 phalanges
VARY = {name: "ratio" for name in RELATIVE} | {p.name: p.kind for p in PARAMETERS if p.name != "pulley_ratio"}
METRICS = ("mu_star", "closing_ejection_free", "kappa_max", "kappa_min", "kappa_mean", "negative_force_fraction",
           "isotropy_error", "closing_margin", "drive_margin", "f1", "f2")  # and f3 … fn for n phalanges
GENERAL = METRICS[:9]  # every metric but the forces, whose names depend on n
PAIR_ONLY = ("mu_star", "closing_ejection_free")  # the paper's quantities of a 2-phalanx finger
CHUNK = 256  # designs per task: enough to batch, small enough to balance the workers and show progress


@dataclass(frozen=True)
class Axis:
    """One swept parameter: its ``--vary`` name and its values (SI, or a plain ratio)."""

    name: str
    values: np.ndarray

    @classmethod
    def parse(cls, text: str, design: Design | None = None) -> "Axis":
        """NAME=LOW:HIGH:N, e.g. r2/r1=0.05:0.95:91, crank_length=20mm:60mm:41 or lengths[1]=25mm:35mm:3 (a name of
        ``design``'s parameters; without a design, of a 2-phalanx finger's)."""
        if "=" not in text:
            raise InputError("--vary", text, "must be NAME=LOW:HIGH:N", "e.g. --vary r2/r1=0.05:0.95:91")
        name, spec = text.split("=", 1)
        name = name.strip()
        kind = axis_kind(name, design)
        parts = spec.split(":")
        if len(parts) != 3:
            raise InputError("--vary", text, "must be NAME=LOW:HIGH:N", "e.g. --vary l2/l1=0.3:2:86")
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


def axis_kind(name: str, design: Design | None = None) -> str:
    """The unit kind of the values of axis `name` ("ratio" for a relative axis); InputError naming the parameters
    the atlas can vary when it is none of them."""
    if design is None or design.n == 2:
        if name in VARY:
            return VARY[name]
        kind = design.transmission.kind if design is not None else None
        p = next((lookup(name, 2, k) for k in ([kind] if kind else ["tendon", "linkage"]) if lookup(name, 2, k)), None)
        if p is not None:
            return p.kind
        raise InputError("--vary", name, "is not a parameter the atlas can vary", "use one of " + ", ".join(VARY))
    p = lookup(name, design.n, design.transmission.kind)
    if p is None:
        names = [q.name for q in parameters(design.n, design.transmission.kind)]
        raise InputError("--vary", name, f"is not a parameter of this {design.n}-phalanx finger",
                         "use one of " + ", ".join(names))
    return p.kind


def _target(name: str, d: Design):
    """(the parameter an axis sets, its reference parameter or None)."""
    if name in RELATIVE and d.n == 2:
        target, ref = RELATIVE[name]
        return BY_NAME[target], (BY_NAME[ref] if ref else None)
    return lookup(name, d.n, d.transmission.kind), None


def check_axis(d: Design, name: str) -> None:
    """InputError unless parameter `name` can be swept on design `d` (e.g. a linkage length on a tendon finger)."""
    if d.n == 2:
        p = _target(name, d)[0]
        if p is None or not p.applies_to(d.transmission.kind):
            other = lookup(name, 2, "linkage" if d.transmission.kind == "tendon" else "tendon")
            what = f"is a {other.transmission} parameter but the finger has a {d.transmission.kind}" if other else \
                "is not a parameter of this finger"
            raise InputError("--vary", name, what, "vary a parameter of this finger")
        return
    axis_kind(name, d)


def apply(d: Design, name: str, value: float) -> Design:
    """The design with one parameter set (a relative axis scales against its reference, e.g. l1)."""
    check_axis(d, name)
    p, ref = _target(name, d)
    return p.set(d, value * ref.get(d) if ref else value)


def current_value(d: Design, name: str) -> float:
    """The value of swept parameter `name` in design `d` (SI, or a ratio); NaN if it does not apply."""
    p, ref = _target(name, d)
    if p is None or not p.applies_to(d.transmission.kind):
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
    if metric == "closing_margin":  # the least torque closing onto the first contact [N·m]
        return closing(d, contact.theta).least
    if metric == "drive_margin":  # the least c_j over the range (< 0: some joint is not driven)
        dr = drive(d)
        return min((j.least for j in dr.joints), default=math.nan)
    f = [float(x) for x in d.contact_forces(contact.k, contact.theta)]
    if metric == "isotropy_error":  # f1 − f2 for 2 phalanges, max f − min f for n
        return f[0] - f[1] if d.n == 2 else max(f) - min(f)
    return f[int(metric[1:]) - 1]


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
    n = inp.design.n
    forces = [f"f{i + 1}" for i in range(n)]
    if metric not in GENERAL + tuple(forces):
        raise InputError("--metric", metric, "is not a metric",
                         "use one of " + ", ".join(GENERAL + tuple(forces)))
    if metric in PAIR_ONLY and n > 2:
        raise InputError("--metric", metric, f"is defined for 2 phalanges: with the object on the distal phalanx only, "
                         f"n - 1 joints of a finger of {n} are free (no one-degree-of-freedom path)",
                         "use isotropy_error, " + ", ".join(forces) + ", kappa_max, kappa_mean or negative_force_fraction")
    for a in axes:
        check_axis(inp.design, a.name)
    if (metric.startswith("kappa") or metric == "negative_force_fraction") and inp.box is None:
        raise InputError("--metric", metric, "needs a kappa box, and the default box (15) lies where this linkage "
                         "cannot close", "add a [kappa_box] within its assemblable arcs to the file")
    contact = inp.contacts[0] if inp.contacts else None
    if (metric in ("isotropy_error", "closing_margin") or metric in forces) and contact is None:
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
    if own:
        from concurrent.futures import ProcessPoolExecutor  # 0.05 s of multiprocessing: here, not in every command

        ex = ProcessPoolExecutor(max_workers=os.cpu_count() or 1, initializer=worker_init)
    else:
        ex = executor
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


MAX_ATLAS_POINTS = 1_000_000


@dataclass(frozen=True)
class Atlas:
    """`synth atlas`: a metric over a sweep of one or two design parameters (the paper's Figs. 7 and 8).

    Examples:
        >>> at = synth.atlas("problems/fig5_tendon.toml", ["r2/r1=0.2:0.6:3"])
        >>> at.metric, at.invalid_points
        ('mu_star', 0)
    """

    metric: str  #: mu_star, closing_ejection_free, kappa_*, negative_force_fraction, isotropy_error, f1 … fn
    names: tuple[str, ...]  #: the swept parameters, x first
    x: np.ndarray  #: values of the first (SI, or a plain ratio)
    y: np.ndarray | None  #: values of the second, or None
    values: np.ndarray  #: values[i, j] at (x[j], y[i]) (one row for one axis); NaN where it cannot be built
    wall_time_s: float  #: time of the sweep [s]
    kinds: tuple[str, ...] = ()  #: the unit kind of each swept parameter ("ratio": a plain number)
    current: tuple[float, ...] = ()  #: the finger's own value of each (NaN where it has none)

    @property
    def invalid_points(self) -> int:
        """Points where the design cannot be built (a linkage that closes nowhere): blank."""
        return int((~np.isfinite(self.values)).sum())

    @property
    def unit(self) -> str:
        """The metric's unit: N for a force or the isotropy error, N*m for the closing margin, else a plain number."""
        if self.metric == "closing_margin":
            return "N*m"
        return "N" if self.metric == "isotropy_error" or (self.metric[0] == "f" and self.metric[1:].isdigit()) else ""

    def to_dict(self) -> dict:
        """The JSON of `synth atlas --json`, without the paths of the files it writes."""
        finite = self.values[np.isfinite(self.values)]
        return {"metric": self.metric, "vary": list(self.names), "shape": list(self.values.shape),
                "wall_time_s": self.wall_time_s, "min": float(finite.min()) if finite.size else None,
                "max": float(finite.max()) if finite.size else None, "invalid_points": self.invalid_points}


def atlas_axes(vary, resolution: int | None = None, design: Design | None = None) -> list[Axis]:
    """The axes of ``vary`` (the ``--vary`` syntax) of ``design``'s parameters, checked with ``resolution`` before
    any work."""
    axes = [Axis.parse(v, design) for v in ([vary] if isinstance(vary, str) else vary)]
    if not 1 <= len(axes) <= 2:
        raise InputError("--vary", len(axes), "must be given once or twice", "vary one or two parameters")
    points = math.prod(len(a.values) for a in axes)
    if points > MAX_ATLAS_POINTS:
        raise InputError("--vary", " ".join(map(str, vary)), f"asks for {points} designs (at most {MAX_ATLAS_POINTS})",
                         "use fewer points per axis")
    if resolution is not None and not (isinstance(resolution, int) and 8 <= resolution <= 2000):
        raise InputError("--resolution", resolution, "must be a whole number from 8 to 2000",
                         "e.g. --resolution 100 (k2 cells of the grasp-state grid)")
    return axes


def atlas(inp, axes: list[Axis], metric: str, resolution: int | None = None, executor: Executor | None = None,
          progress=None) -> Atlas:
    """The sweep of ``axes`` over a finger file ``inp``, timed, with each axis's unit kind and the finger's own
    value."""
    t = time.perf_counter()
    Z = sweep(inp, axes, metric, executor, progress, resolution)
    return Atlas(metric, tuple(a.name for a in axes), axes[0].values, axes[1].values if len(axes) == 2 else None, Z,
                 time.perf_counter() - t, tuple(axis_kind(a.name, inp.design) for a in axes),
                 tuple(current_value(inp.design, a.name) for a in axes))
