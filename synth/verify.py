"""Re-check a solver's design with the analysis core, independently of how it was found."""
from __future__ import annotations

import math

import numpy as np

from .criteria.ejection import ejection_report
from .criteria.stability import mu_star
from .errors import SynthError
from .finger import TWO_PI, cylinder_contact
from .problem import CylinderTarget, Requirements, blocks

ISO_TOL = 1e-6  # |f1 − f2| ≤ ISO_TOL · Ta/l1 counts as exact isotropy
VIOL_TOL = 1e-6  # margins are scaled (by Ta/l1 or l1), see problem.blocks


def _uncovered(design, req: Requirements) -> float:
    """Length [rad] of the range of motion where the finger cannot be (0 = assembles everywhere)."""
    need = TWO_PI if req.theta2_limits is None else req.theta2_limits[1] - req.theta2_limits[0]
    arcs = design.allowed_arcs()
    have = TWO_PI if arcs is None else sum(b - a for a, b in arcs)
    return max(need - have, 0.0)


def verify(req: Requirements, x) -> dict:
    """Every requirement, met or not, computed afresh. ``ok`` is True iff all hard ones are met."""
    try:
        d = req.design(x)
    except SynthError as e:
        return {"ok": False, "requirements": {"buildable": {"met": False, "message": str(e)}}}
    l1, Ta = d.l1, d.torque
    rows, reqs = [], {}
    for t in req.targets:
        if isinstance(t, CylinderTarget):
            k1, k2, th, th1 = cylinder_contact(t.x, t.y, t.diameter / 2, l1)
        else:
            k1, k2, th, th1 = t.k1, t.k2, t.theta2, None
        on = 0 < k1 <= l1 * (1 + 1e-9) and 0 < k2 <= d.l2 * (1 + 1e-9) and bool(d.allowed(th))
        f1, f2 = (float(f) for f in d.forces(k1, k2, th)) if on else (math.nan, math.nan)
        rows.append({"k1": float(k1), "k2": float(k2), "theta2": float(th), "theta1": th1, "on_finger": on,
                     "f1": f1, "f2": f2, "f1_minus_f2": f1 - f2,
                     "kappa": abs(f2 - f1) / f2 if on and f2 > 0 else None})
    on_all = all(r["on_finger"] for r in rows)
    reqs["contact"] = {"met": on_all, "value": [r["on_finger"] for r in rows]}
    fmin = req.force_min if req.force_min is not None else 0.0
    if rows:  # no targets (a pure μ* objective): no force requirement to check
        low = min(min(r["f1"], r["f2"]) for r in rows) if on_all else -math.inf
        reqs["forces.min"] = {"met": bool(low > fmin or (req.force_min is not None and low >= fmin - 1e-9 * Ta / l1)),
                              "value": low, "required": f">= {fmin}" if req.force_min is not None else "> 0"}
    if req.force_max is not None and rows:
        high = max(max(r["f1"], r["f2"]) for r in rows) if on_all else math.inf
        reqs["forces.max"] = {"met": bool(high <= req.force_max + 1e-9 * Ta / l1), "value": high,
                              "required": f"<= {req.force_max}"}
    if req.transmission == "linkage":
        gap = _uncovered(d, req)
        reqs["linkage.assembly"] = {"met": gap <= 1e-9, "value": gap, "required": "assembles over the whole range"}
    ej = ejection_report(d, 4001)
    if req.closing_ejection_free:
        reqs["stability.closing_ejection_free"] = {"met": ej.closing_ejection_free,
                                                   "value": ej.equilibrium_curve_max, "required": f"< l2 = {d.l2}"}
    try:
        mu = mu_star(d)
        mu_val, parts = mu.mu_star, mu.parts
    except SynthError:
        mu_val, parts = None, None
    if req.min_mu_star is not None:
        reqs["stability.min_mu_star"] = {"met": mu_val is not None and mu_val >= req.min_mu_star,
                                         "value": mu_val, "required": f">= {req.min_mu_star}"}
    iso = max((abs(r["f1_minus_f2"]) for r in rows), default=0.0) if on_all else math.inf
    exact = iso <= ISO_TOL * Ta / l1
    if req.objective == "isotropy":
        reqs["objective.isotropy"] = {"met": exact, "value": iso, "required": "f1 = f2 at every target",
                                      "hard": False}
    v = req.values(np.asarray(x, float))
    data = [np.asarray(t.data(), float) for t in req.targets]
    with np.errstate(all="ignore"):
        b = blocks(req, v, data, grid=req.theta2_grid(4001))
    b.pop("isotropy", None), b.pop("isotropy.exact", None)
    worst = max((max(0.0, -float(m)) for ms in b.values() for m in ms), default=0.0)
    ok = all(r["met"] for r in reqs.values() if r.get("hard", True))
    return {"ok": ok, "targets": rows, "isotropy_error": iso, "isotropy_exact": exact,
            "mu_star": mu_val, "mu_star_parts": parts, "closing_ejection_free": ej.closing_ejection_free,
            "equilibrium_curve_max": ej.equilibrium_curve_max,
            "opening_ejection_prevented_by_limit": ej.opening_ejection_prevented_by_limit, "max_violation": worst, "requirements": reqs}
