"""The results as text a person reads: `synth analyze`, `design`, `simulate`, `robust` and `pareto`, and the rows and
checks of a design-review report. Every function takes the typed result (an Analysis, a DesignResult, …), in
display units (mm, deg, N)."""
from __future__ import annotations

import math
from pathlib import Path

from ..analysis.analysis import Analysis, held_phalanges
from ..analysis.isotropy import Box
from ..model.parameters import BY_NAME, lookup
from ..model.units import ISOTROPY_ROUND_OFF, SI, clean, fmt, quantity
from ..sim.results import FORCE_TOL, GRASP_OUTCOMES, LEFT_REASONS


# -- a design --------------------------------------------------------------------------------------
def _force_scale(d) -> float:
    """Ta/l1 [N], the scale of a design's forces: what is within units.ROUND_OFF of it prints as 0."""
    return d.torque / d.finger.lengths[0] if d is not None else 1.0


def _iso(x: float, d) -> float:
    """An isotropy error (or a difference of two) [N] as printed: 0 within exact isotropy (1e-6 Ta/l1)."""
    return clean(x, _force_scale(d), ISOTROPY_ROUND_OFF)


def design_lines(d) -> list[str]:
    """The lines of a design (2 phalanges: its lengths, transmission, spring and Ta; n: its lists)."""
    if d.n > 2:
        return _lists(d) + [f"actuation torque {fmt(d.torque, 'torque')}"]
    t = d.transmission
    if t.kind == "tendon":
        tr = f"tendon   r1 = {fmt(t.r1, 'length')}, r2 = {fmt(t.r2, 'length')} (r2/r1 = {t.alpha:.6g})"
    else:
        tr = (f"linkage  a = {fmt(t.a, 'length')}, b = {fmt(t.b, 'length')}, c = {fmt(t.c, 'length')}, "
              f"psi = {fmt(t.psi, 'angle')}, mode {t.mode}")
    spring = (f"spring   ks = {fmt(d.spring.ks, 'stiffness')}, neutral {fmt(d.spring.theta2_0, 'angle')};  "
              if d.spring.ks > 0 else "no spring;  ")
    return [tr, spring + f"Ta = {fmt(d.torque, 'torque')}"]


def _lists(d) -> list[str]:
    """An n-phalanx design's lines: lengths and limits, transmission, springs."""
    f, sp, t = d.finger, d.spring, d.transmission
    L = [f"finger   {d.n} phalanges, l = " + ", ".join(fmt(x, "length") for x in f.lengths)
         + ("" if all(x is None for x in f.limits) else "; joints 2..n within " + ", ".join(
             "free" if x is None else f"{fmt(x[0], 'angle')}..{fmt(x[1], 'angle')}" for x in f.limits))]
    if f.base_limits is not None:
        L[-1] += f"; joint 1 within {fmt(f.base_limits[0], 'angle')}..{fmt(f.base_limits[1], 'angle')}"
    if t.kind == "tendon":
        L.append("tendon   pulley radii r = " + ", ".join(fmt(x, "length") for x in t.radii))
    else:
        L.append(f"linkage  a cascade of {d.n - 1} four-bars: " + "; ".join(
            f"a {fmt(s.a, 'length')}, b {fmt(s.b, 'length')}, c {fmt(s.c, 'length')}, psi {fmt(s.psi, 'angle')}, "
            f"{s.mode}" for s in t.stages))
    if any(sp.stiffness):
        L.append("springs  ks = " + ", ".join(fmt(x, "stiffness") for x in sp.stiffness) + "; neutral "
                 + ", ".join(fmt(x, "angle") for x in sp.neutral_angle))
    if sp.at_base:
        L.append(f"joint 1  spring ks = {fmt(sp.base_stiffness, 'stiffness')}, neutral "
                 f"{fmt(sp.base_neutral_angle, 'angle')} (theta1 enters the forces)")
    return L


# -- an analysis -----------------------------------------------------------------------------------
def summary(a: Analysis) -> str:
    """Text of `synth analyze`: every force and the κ box, and μ* with the ejection rules (the distal pair's for n)."""
    return _pair_summary(a) if a.design.n == 2 else _lists_summary(a)


def _lists_summary(a: Analysis) -> str:
    d = a.design
    n = d.n
    L = design_lines(d)
    for i, c in enumerate(a.contacts):
        L.append("")
        L.append(f"contact {i}: k = " + ", ".join(fmt(x, "length") for x in c.k) + "; theta = "
                 + ", ".join(fmt(x, "angle") for x in c.theta[0 if d.spring.at_base else 1:]))
        fs = _force_scale(d)
        L.append("  forces  " + ", ".join(f"f{j + 1} = {clean(f, fs):.4g} N" for j, f in enumerate(c.forces)))
        kap = "-" if c.kappa is None else f"{clean(c.kappa):.4g}"
        L.append(f"  isotropy error {_iso(c.isotropy_error, d):.4g} N, kappa {kap}"
                 + (f"; loses contact on phalanx {', '.join(map(str, c.loses_contact))}" if c.loses_contact else ""))
        if c.isotropic_radii is not None:
            L.append("  isotropic here with r = " + ", ".join(fmt(x, "length") for x in c.isotropic_radii))
    b = a.box
    if b is not None:
        L.append("")
        how = "" if b.method == "grid" else (f" (a scrambled Sobol sample of the {b.box.situations:.3g}-point grid, "
                                             f"seed {b.seed}; 95 % intervals in --json)")
        L.append(f"box (15) for {n} phalanges, {b.situations} situations{how}: every force > 0 on "
                 f"{100 * b.all_positive:.1f} %; "
                 + ("no situation has every force > 0, so no kappa" if b.kappa_mean is None else
                    f"kappa max {b.kappa_max:.4g}, min {clean(b.kappa_min):.4g}, mean {b.kappa_mean:.4g}")
                 + ("" if b.closes == 1 else f" (of the {100 * b.closes:.1f} % where every four-bar stage closes)"))
        L.append("  force <= 0 on " + ", ".join(f"phalanx {j + 1}: {100 * x:.1f} %" for j, x in enumerate(b.loses_contact)))
        L.append("  first to lose contact " + ", ".join(f"phalanx {j + 1}: {100 * x:.1f} %"
                                                        for j, x in enumerate(b.first_to_lose)))
    L.append("")
    L += _build_lines(a) + closing_lines(a)
    st = a.stability
    if st is not None:
        e = st.ejection
        L.append(f"distal pair ({held_phalanges(n)} held, the object on phalanx {n} only): mu* {st.mu_star:.4f} "
                 f"(closing-ejection {st.closing_ejection:.4f}, opening-ejection {st.opening_ejection:.4f}, "
                 f"never settles {st.never_settles:.4f})")
        m = e.equilibrium_curve_max
        L.append(f"  closing-ejection {'free' if e.closing_ejection_free else 'possible'} (max e = "
                 + ("-" if m is None else f"{fmt(m, 'length')} at theta{n} {fmt(e.equilibrium_curve_max_theta2, 'angle')}")
                 + f", l{n} = {fmt(st.design.l2, 'length')}); opening-ejection "
                 + ("prevented by the limit" if e.opening_ejection_prevented_by_limit else
                    f"not prevented by a limit (theta{n}_min < 0 or none)"))
    else:
        L.append(f"distal pair mu*: not defined ({a.stability_why_not})")
    from ..analysis.analysis import NOT_COVERED

    L.append("not covered for n phalanges: " + "; ".join(NOT_COVERED))
    return "\n".join(L + _warning_lines(a))


def _pair_summary(a: Analysis) -> str:
    d = a.design
    f = d.finger
    lim = "full circle" if not f.limited else f"{fmt(f.theta2_min, 'angle')} .. {fmt(f.theta2_max, 'angle')}"
    tr, spring = design_lines(d)
    L = [f"finger   l1 = {fmt(d.l1, 'length')}, l2 = {fmt(d.l2, 'length')}, theta2 {lim}", tr]
    if a.allowed_theta2 is not None:
        L.append("reaches  theta2 in " + ", ".join(f"[{fmt(lo, 'angle')}, {fmt(hi, 'angle')}]"
                                                  for lo, hi in a.allowed_theta2))
    L.append(spring)
    st = a.stability
    L.append("")
    L.append(f"mu*      {st.mu_star:.4f}   (closing-ejection {st.closing_ejection:.4f}, "
             f"opening-ejection {st.opening_ejection:.4f}, never settles {st.never_settles:.4f})")
    e = st.ejection
    m = e.equilibrium_curve_max
    L.append(f"closing-ejection free: {'yes' if e.closing_ejection_free else 'NO'}   "
             f"(max e(theta2) = {'none on the phalanx' if m is None else fmt(m, 'length')}, "
             f"l2 = {fmt(d.l2, 'length')})")
    L.append(f"opening-ejection prevented by a lower limit >= 0: "
             f"{'yes' if e.opening_ejection_prevented_by_limit else 'no'}")
    L += _build_lines(a)
    L += closing_lines(a)
    k = a.box
    L.append("")
    if k is None:
        L.append("kappa: the default box (15) lies where the linkage cannot close; give a [kappa_box] within its arcs")
        return "\n".join(L + _contact_lines(a) + _warning_lines(a))
    b = k.box
    how = f"({b.points}^3 points)" if k.method == "grid" else \
        f"({k.situations} points of a scrambled Sobol sample, seed {k.seed})"
    L.append(f"kappa over box k1 {fmt(b.k1[0], 'length')}..{fmt(b.k1[1], 'length')}, "
             f"k2 {fmt(b.k2[0], 'length')}..{fmt(b.k2[1], 'length')}, "
             f"theta2 {fmt(b.theta2[0], 'angle')}..{fmt(b.theta2[1], 'angle')} {how}:")
    if k.kappa_max is None:
        L.append("  no situation in the box has both forces positive")
    else:
        L.append(f"  max {k.kappa_max:.4f}, min {clean(k.kappa_min):.4g}, mean {k.kappa_mean:.4f} (where f1, f2 > 0)")
    L.append(f"  some force <= 0 in {100 * k.negative_force_fraction:.2f}% of the box; "
             f"|f1/f2 - 1| <= {k.tolerance:g} in {100 * k.tolerance_band_fraction:.2f}%")
    return "\n".join(L + _contact_lines(a) + _warning_lines(a))


def _build_lines(a: Analysis) -> list[str]:
    """Transmission angle, actuator force and clearance, as `synth analyze` prints them."""
    L = []
    g = a.transmission_angle
    if g is not None:
        L.append(f"transmission angle at B {fmt(g[0], 'angle')} .. {fmt(g[1], 'angle')} over the range "
                 f"({'four-bar' if a.design.n == 2 else 'every stage'}; 40 .. 140 deg is the usual rule, 90 deg best)")
    if a.design.transmission.kind == "tendon":
        L.append(f"tendon tension Ta/r1 = {a.actuator_force:.4g} N (the actuator's pull)")
    elif a.actuator_force is not None:
        L.append(f"crank pin force Ta/a = {a.actuator_force:.4g} N")
    c = a.clearance
    if c is not None:
        parts = [] if c.palm is None else [f"palm {'-' if c.palm is None else fmt(c.palm, 'length')} ({c.palm_link})"]
        parts += [f"object {i} {'-' if d is None else fmt(d, 'length')} ({link})"
                  for i, (d, link) in enumerate(zip(c.objects, c.object_links))]
        L.append("clearance " + ", ".join(parts) + " (least distance of a part; < 0 crosses)")
    return L


def closing_lines(a: Analysis) -> list[str]:
    """The closing sequence as `synth analyze` prints it: the drive over the range, and the least closing torque of
    each contact (analysis/closing.py)."""
    L, dr = [], a.drive
    if dr is not None and dr.joints:
        least = min(dr.joints, key=lambda j: j.least)
        gam = [j.gamma for j in dr.joints if j.gamma is not None]
        band = (f"; transmission angle {fmt(min(g[0] for g in gam), 'angle')} .. {fmt(max(g[1] for g in gam), 'angle')}"
                f" (band {fmt(dr.min_transmission_angle, 'angle')} .. {fmt(math.pi - dr.min_transmission_angle, 'angle')})"
                if gam else "")
        L.append(f"drive    {'yes: the transmission turns' if dr.ok else 'NO: the transmission does not turn'} every "
                 f"joint in flexion over the range (least joint torque per unit Ta {least.least:.3g}, at joint "
                 f"{least.joint}{band})")
    for i, c in enumerate(a.closing):
        j = min(c.joints, key=lambda x: x.least if math.isfinite(x.least) else -math.inf)
        way = (f" on its way from {fmt(j.start, 'angle')} to {fmt(j.end, 'angle')}" if fmt(j.start, 'angle') !=
               fmt(j.end, 'angle') else ", where its closing starts")  # not "from 0 deg to 0 deg"
        where = j.reason or f"least torque {quantity(j.least, 'N*m')} at theta{j.joint} = {fmt(j.at, 'angle')}{way}"
        L.append(f"closes   onto contact {i}: {'yes' if c.ok else 'NO'} ({where})")
    return L


def _warning_lines(a: Analysis) -> list[str]:
    w = a.warnings
    return ([""] + [f"warning: {x}" for x in w]) if w else []


def _contact_lines(a: Analysis) -> list[str]:
    L = []
    if a.contacts:
        L.append("")
        L.append("contacts        k1        k2    theta2        f1        f2     kappa")
        fs = _force_scale(a.design)
        for c in a.contacts:
            kap = "-" if c.kappa is None else f"{clean(c.kappa):.4f}"
            L.append(f"          {c.k1 * 1e3:7.2f}mm {c.k2 * 1e3:7.2f}mm {math.degrees(c.theta2):7.2f}deg "
                     f"{clean(c.f1, fs):8.4g}N {clean(c.f2, fs):8.4g}N {kap:>9}")
    return L


def report_title(source, name: str | None = None, what: str = "") -> str:
    """A report's title: the design's ``name`` where one is given, else the stem of the problem file ``source`` (a
    path: "problems/tendon_objects.toml" → "tendon_objects", never its ".toml"), and ": ``what``" after it if given
    (e.g. "the design found")."""
    head = (name or "").strip() or Path(str(source)).stem or str(source)
    return f"{head}: {what}" if what else head


def box_ranges(design, box) -> str:
    """The κ box as a figure names it: "box (15)" or "κ box", and the joint angles it covers, each beside the joint's
    own range where the box reaches past it, e.g. "box (15): θ2, θ3 0..90°" or "κ box: θ2 0..90° (joint 2: 0..60°)"."""
    deg = lambda r: f"{math.degrees(r[0]):.4g}..{math.degrees(r[1]):.4g}°"  # noqa: E731
    paper = box.k == Box.paper(design.finger).k and box.theta == Box.paper(design.finger).theta
    groups = {}  # one range: the joints with it
    for j, r in enumerate(box.theta, start=2):
        lim = design.finger.joint_limits(j)
        past = lim is not None and (r[0] < lim[0] - 1e-9 or r[1] > lim[1] + 1e-9)
        groups.setdefault(deg(r) + (f" (joint {j}: {deg(lim)})" if past else ""), []).append(f"θ{j}")
    return ("box (15)" if paper else "κ box") + ": " + "; ".join(f"{', '.join(js)} {r}" for r, js in groups.items())


def key_numbers(a: Analysis) -> list[tuple[str, str, str]]:
    """(name, value, what it means) rows of a design-review report's table, in display units."""
    return _pair_numbers(a) if a.design.n == 2 else _lists_numbers(a)


def _pair_numbers(a: Analysis) -> list[tuple[str, str, str]]:
    d = a.design
    t, f = d.transmission, d.finger
    rows = [("proximal length l1", fmt(d.l1, "length"), ""), ("distal length l2", fmt(d.l2, "length"), "")]
    if t.kind == "tendon":
        rows += [("pulley radii r1, r2", f"{fmt(t.r1, 'length')}, {fmt(t.r2, 'length')}", "pitch radii"),
                 ("pulley ratio r2/r1", f"{t.alpha:.4g}", "alpha; the transmission ratio is R = -alpha")]
    else:
        rows += [("crank a, coupler b", f"{fmt(t.a, 'length')}, {fmt(t.b, 'length')}", ""),
                 ("output c, angle psi", f"{fmt(t.c, 'length')}, {fmt(t.psi, 'angle')}", ""),
                 ("assembly mode", t.mode, "the side of O->B that A lies on")]
    if d.spring.ks > 0:
        rows.append(("spring ks, neutral", f"{fmt(d.spring.ks, 'stiffness')}, {fmt(d.spring.theta2_0, 'angle')}",
                     "torsion spring at O1"))
    rows.append(("actuation torque Ta", fmt(d.torque, "torque"), "at the proximal joint O"))
    if t.kind == "tendon":
        rows.append(("tendon tension", f"{a.actuator_force:.4g} N", "Ta/r1: what the actuator pulls"))
    elif a.actuator_force is not None:
        rows.append(("crank pin force", f"{a.actuator_force:.4g} N", "Ta/a at the crank pin A"))
    g = a.transmission_angle
    if g is not None:
        rows.append(("transmission angle", f"{fmt(g[0], 'angle')} .. {fmt(g[1], 'angle')}",
                     "at B over the range; 90 deg best, 40..140 deg usual"))
    rows.append(("theta2 range", "full circle" if not f.limited else
                 f"{fmt(f.theta2_min, 'angle')} .. {fmt(f.theta2_max, 'angle')}", "distal joint limits"))
    st = a.stability
    rows += [("mu*", f"{st.mu_star:.4f}", "stable share of the grasp-state plane (eq. 17); 1 is best"),
             ("  closing / opening", f"{st.closing_ejection:.4f} / {st.opening_ejection:.4f}",
              "shares ejected while closing / opening"),
             ("closing-ejection free", "yes" if st.ejection.closing_ejection_free else "NO",
              "f1 >= 0 at the fingertip over the range (eq. 19)")]
    k = a.box
    if k is not None and k.kappa_max is not None:
        rows.append(("kappa max / mean", f"{k.kappa_max:.3g} / {k.kappa_mean:.3g}",
                     f"|f2 - f1|/f2 (eq. 14) over {box_ranges(d, k.box)} where f1, f2 > 0; 0 = isotropic"))
    if a.contacts:
        iso = _iso(max(abs(c.f1_minus_f2) for c in a.contacts), d)
        rows.append(("isotropy error", f"{iso:.4g} N", "max |f1 - f2| over the contacts; 0 = isotropic"))
    c = a.clearance
    if c is not None and c.least is not None:
        rows.append(("clearance", fmt(c.least, "length"), "least distance of a part (link or pulley) to the palm or an object; < 0 crosses"))
    return rows


def _lists_numbers(a: Analysis) -> list[tuple[str, str, str]]:
    d = a.design
    n, t, sp = d.n, d.transmission, d.spring
    rows = [("phalanges n", str(n), "joint 1 at the palm"),
            ("lengths l1..ln", ", ".join(fmt(x, "length") for x in d.finger.lengths), "palm side first")]
    if t.kind == "tendon":
        rows.append(("pulley radii r1..rn", ", ".join(fmt(x, "length") for x in t.radii), "one tendon; c_i = r_i/r1"))
    else:
        for i, s in enumerate(t.stages):
            rows.append((f"stages[{i}] a, b, c, psi", f"{fmt(s.a, 'length')}, {fmt(s.b, 'length')}, "
                         f"{fmt(s.c, 'length')}, {fmt(s.psi, 'angle')}", f"four-bar on phalanx {i + 1}, drives joint "
                         f"{i + 2}, {s.mode}"))
    if any(sp.stiffness) or sp.at_base:
        ks = [sp.base_stiffness, *sp.stiffness]
        rows.append(("springs ks1..ksn", ", ".join(fmt(x, "stiffness") for x in ks), "torsion springs, per joint"))
    rows.append(("actuation torque Ta", fmt(d.torque, "torque"), "at joint 1"))
    fs = _force_scale(d)
    for i, c in enumerate(a.contacts):
        kap = "-" if c.kappa is None else f"{clean(c.kappa):.3g}"
        rows.append((f"contact {i}", ", ".join(f"{clean(f, fs):.4g}" for f in c.forces) + " N",
                     f"f1..fn; isotropy error {_iso(c.isotropy_error, d):.3g} N, kappa {kap}"))
    b = a.box
    if b is not None:
        rows.append(("box: every force > 0", f"{100 * b.all_positive:.1f} %", f"of {b.situations} situations over "
                     f"{box_ranges(d, b.box)}"))
        if b.kappa_mean is not None:
            rows.append(("kappa max / mean", f"{b.kappa_max:.3g} / {b.kappa_mean:.3g}",
                         "(max f - min f)/f_n where every force > 0; 0 = isotropic"))
    if a.stability is not None:
        rows.append(("distal pair mu*", f"{a.stability.mu_star:.4f}", f"{held_phalanges(n)} held, the object on "
                     f"phalanx {n} only: stable share of its grasp-state plane"))
    return rows


def analysis_checks(a: Analysis) -> list[tuple[str, bool, str, str]]:
    """(check, met, value, bound) of a finger file's analysis, for a report without a requirements file: each
    contact held (every force > 0), closing-ejection (the distal pair's for n), clearance and the transmission-angle
    rule."""
    d = a.design
    seq = _closing_checks(a)
    if d.n > 2:
        out = seq + [(f"contact {i}: every force > 0", min(c.forces) > 0,
                      f"min {clean(min(c.forces), _force_scale(d)):.4g} N", "> 0 N")
                     for i, c in enumerate(a.contacts)]
        st = a.stability
        if st is not None:
            e, n = st.ejection, d.n
            out.append(("distal pair closing-ejection free", e.closing_ejection_free,
                        "-" if e.equilibrium_curve_max is None else fmt(e.equilibrium_curve_max, "length"),
                        f"< l{n} = {fmt(st.design.l2, 'length')}"))
            out.append(("distal pair opening-ejection prevented", e.opening_ejection_prevented_by_limit,
                        "-" if not st.design.finger.limited else fmt(st.design.finger.theta2_min, "angle"),
                        f"theta{n}_min >= 0"))
        return out
    fs = _force_scale(d)  # a force at round-off reads 0 N, as analyze prints it
    out = seq + [(f"contact {i}: f1, f2 > 0", c.f1 > 0 and c.f2 > 0, f"{clean(c.f1, fs):.4g} N, {clean(c.f2, fs):.4g} N",
                  "> 0 N")
                 for i, c in enumerate(a.contacts)]
    e = a.stability.ejection
    m = e.equilibrium_curve_max
    out.append(("closing-ejection free", e.closing_ejection_free, "-" if m is None else fmt(m, "length"),
                f"< l2 = {fmt(d.l2, 'length')}"))
    c = a.clearance
    if c is not None and c.least is not None:
        out.append(("parts clear of palm and objects", c.least >= 0, fmt(c.least, "length"), ">= 0 mm"))
    g = a.transmission_angle
    if g is not None:
        out.append(("transmission angle 40..140 deg", g[0] >= math.radians(40) and g[1] <= math.radians(140),
                    f"{fmt(g[0], 'angle')} .. {fmt(g[1], 'angle')}", "40 .. 140 deg"))
    return out


def _closing_checks(a: Analysis) -> list[tuple[str, bool, str, str]]:
    """The drive and each contact's closing as report checks."""
    out = []
    if a.drive is not None and a.drive.joints:
        least = min(j.least for j in a.drive.joints)
        out.append(("the transmission drives every joint over the range", a.drive.ok, f"least torque/Ta {least:.3g}",
                    "> 0, no dead point"))
    for i, c in enumerate(a.closing):
        out.append((f"contact {i}: each phalanx closes onto it in turn", c.ok,
                    "-" if not math.isfinite(c.least) else quantity(c.least, "N*m"), "> 0 N·mm"))
    return out


# -- a design result -------------------------------------------------------------------------------
def design_checks(result) -> list[tuple[str, bool, str, str]]:
    """(requirement, met, value, bound) of a `synth.app.api.DesignResult`, in words and display units."""
    out = []
    d = result.design
    for name, q in result.verification.requirements.items():
        value, bound = _value_and_bound(name, q, d)
        out.append((f"{name}" + ("" if q.hard else " (soft)") + f": {check_text(name, q, d)}",
                    bool(q.met), value, bound))
    return out


def _value_and_bound(name: str, q, d) -> tuple[str, str]:
    """A requirement's value and bound columns, each with its unit, and in words where the number alone would read
    as a tautology ("0 deg <= 0 deg", "1 == 1")."""
    if name == "contact":
        return f"{int(q.value)} of {int(q.required)}", "all"
    if name.endswith("linkage.assembly") and q.unit == "rad":  # the part of the range it cannot close over
        return ("the whole range" if q.met else f"not over {fmt(q.value, 'angle')}"), "closes over the range"
    if q.value is None:
        return "-", "" if q.comparison is None else f"{q.comparison} {quantity(q.required, q.unit)}"
    unitless = q.unit == ""
    value = f"{clean(q.value):.4g}" if unitless else quantity(clean(q.value, _force_scale(d) if q.unit == "N"
                                                                     else 1e-3), q.unit)
    bound = "" if q.comparison is None else f"{q.comparison} {quantity(q.required, q.unit)}"
    return value, bound


def _bound_advice(b) -> str:
    """What a designer can do about a parameter at its bound (a `synth.synthesis.requirements.AtBound`);
    never past a physical limit."""
    if b.bound == "min" and b.value <= 0:
        return "it cannot go lower: no spring is the softest"
    if b.bound == "min" and "neutral_angle" not in b.parameter and b.kind == "length":
        return "the optimum would be smaller: lower its min if the part can be smaller"
    return "the optimum would go further: widen it if the part allows"


def check_text(name: str, c, design=None) -> str:
    """One requirement (a `synth.synthesis.verify.Check`) in words, e.g. "3 target contacts, all on the
    phalanges"."""
    met = c.met
    if name == "contact":
        n, on = int(c.required), int(c.value)
        return (f"{n} target contact{'s' * (n != 1)}, all on the phalanges and within the limits" if met else
                f"{on} of {n} target contacts on the phalanges and within the limits")
    if name.endswith("linkage.assembly"):
        if c.unit != "rad":  # a cascade: the least sin²δ over its joint range
            return (f"every four-bar closes over the joint range (least sin^2 delta {c.value:.3g})" if met else
                    f"some four-bar does not close over the joint range (least sin^2 delta {c.value:.3g})")
        return ("the linkage closes over the whole range" if met else
                f"the linkage cannot close over {fmt(c.value, 'angle')} of the range")
    if name.endswith("forces.min") and c.comparison == ">":
        return f"every contact force > 0: the least is {quantity(c.value, 'N')}"
    if name.endswith("forces.min"):
        return f"every contact force >= {quantity(c.required, 'N')}: the least is {quantity(c.value, 'N')}"
    if name.endswith("forces.max"):
        return f"every contact force <= {quantity(c.required, 'N')}: the largest is {quantity(c.value, 'N')}"
    if name.endswith("stability.closing_ejection_free") and c.detail.get("value_is") == "max e(theta2) on the phalanx":
        return (f"free of closing-ejection: the equilibrium curve reaches {quantity(c.value, 'm')}, below the "
                f"fingertip at l2 = {quantity(c.required, 'm')}" if met else
                f"not free of closing-ejection: the equilibrium curve reaches {quantity(c.value, 'm')}, not below the "
                f"fingertip at l2 = {quantity(c.required, 'm')}")
    if name.endswith("closing.drive"):
        return ("the transmission turns every joint in flexion over the range, away from its dead points "
                f"(least joint torque per unit Ta {c.value:.3g})" if met else "the transmission does not drive its range: "
                + "; ".join(c.detail.get("failures", [])))
    if name.endswith("clearance.objects") or name.endswith("clearance.palm"):
        what = "the cylinder targets at their wraps" if name.endswith("objects") else "the palm at each grasp and on the way"
        if met:
            least = clean(c.value, 0.1)  # within 1e-9 m of 0 (verification's 1e-9 l1): the solver's round-off
            return f"every part clear of {what}: the least distance is {quantity(least, 'm')}"
        return "; ".join(c.detail.get("failures", [])) or f"a part comes {quantity(c.value, 'm')} from {what}"
    if name.endswith("closing.targets"):
        return (f"each phalanx closes onto every cylinder target (least closing torque {quantity(c.value, 'N*m')})"
                if met else "the finger does not close onto every target: " + "; ".join(c.detail.get("failures", [])))
    if name == "objective.isotropy":
        equal = "f1 = f2" if design is None or design.n == 2 else "every force equal"
        err = "max |f1 - f2|" if design is None or design.n == 2 else "max f - min f"
        return (f"{equal} at every target ({err} = {_iso(c.value, design):.3g} N)" if met else
                f"{equal} not met exactly: {err} = {quantity(c.value, 'N')} (soft: reported, not enforced)")
    if name.endswith("stability.closing_ejection_free") and c.detail.get("value_is") == "closing_ejection_margin":
        return (f"free of closing-ejection over the tolerance box: the least fingertip margin k1 k2 f1/(Ta l1) over "
                f"the range is {clean(c.value):.4g} ({'>=' if met else '<'} 0)")
    if name.endswith("linkage.assembly") and c.detail.get("value_is", "").startswith("assembly_margin"):
        return (f"the loop closes over the tolerance box: the least sin^2 of its angle at the crank pivot is "
                f"{clean(c.value):.4g} ({'>=' if met else '<'} 0)")
    if name.endswith("min_mu_star"):
        return f"mu* >= {c.required:.4g}: the least is {c.value:.4f}" if c.value is not None else f"mu* >= {c.required:.4g}"
    if c.comparison is None:
        return c.message or ""
    val = "-" if c.value is None else quantity(c.value, c.unit)
    return f"{val} {c.comparison} {quantity(c.required, c.unit)}"


def outcome_summary(result, sim=None) -> str:
    """Text of `synth design` (a `synth.app.api.DesignResult`), with the MuJoCo check ``sim`` (a
    `synth.sim.results.Simulation`) when it ran."""
    out, ver, d, req = result.outcome, result.verification, result.design, result.requirements_in
    iso = out.isotropy
    inexact = iso is not None and not iso.exact
    pair = d is None or d.n == 2
    equal = "f1 = f2" if pair else "every force equal"
    fs = _force_scale(d if d is not None else None)

    def N(x) -> str:  # an isotropy error [N], 0 within exact isotropy
        return f"{_iso(x, d):.4g} N"

    L = [("DESIGN MEETS EVERY HARD REQUIREMENT" + (f"; {equal} is NOT met exactly (see isotropy below)"
                                                  if inexact else "") if result.success else "NO DESIGN: " + result.message)]
    if d is not None:
        if d.n == 2:
            L.append(f"l1 = {fmt(d.l1, 'length')}, l2 = {fmt(d.l2, 'length')}")
        L += design_lines(d)
        for b in req.at_bounds(out.result.x):
            L.append(f"at a bound: {b.parameter} = {quantity(b.value, '' if b.kind == 'ratio' else SI[b.kind])}"
                     f" (its {b.bound}; " + _bound_advice(b) + ")")
    r = out.result
    L.append(f"solver  {r.solver}: {r.status}, {r.n_iter} iterations, {1e3 * r.wall_time_s:.1f} ms")
    if ver.targets:
        L.append("verified by the analysis core:")
        for i, t in enumerate(ver.targets):
            if t.n > 2:
                L.append(f"  target {i}: k = " + ", ".join(fmt(x, "length") for x in t.k) + "; theta = "
                         + ", ".join(fmt(x, "angle") for x in t.theta[1:]) + ": "
                         + ", ".join(f"f{j + 1} = {clean(x, fs):.5g} N" for j, x in enumerate(t.forces)))
            else:
                L.append(f"  target {i}: k1 = {fmt(t.k1, 'length')}, k2 = {fmt(t.k2, 'length')}, "
                         f"theta2 = {fmt(t.theta2, 'angle')}: f1 = {clean(t.f1, fs):.5g} N, f2 = {clean(t.f2, fs):.5g} N")
        if pair:
            mu = ver.mu_star
            L.append(f"  max |f1 - f2| = {_iso(ver.isotropy_error, d):.3g} N; mu* = {'-' if mu is None else f'{mu:.4f}'}; "
                     f"closing-ejection free: {'yes' if ver.closing_ejection_free else 'no'}; "
                     f"worst constraint violation {ver.violation.text()}")
        else:
            L.append(f"  isotropy error (worst target, max f - min f) = {_iso(ver.isotropy_error, d):.3g} N; "
                     f"worst constraint violation {ver.violation.text()}")
    if inexact:
        L.append("isotropy: " + iso.reason)
        L.append("          chosen: " + iso.fallback)
    for name, q in ver.requirements.items():
        mark = "ok " if q.met else ("-- " if not q.hard else "NO ")
        text = check_text(name, q, d)
        L.append(f"  [{mark}] {name}: {text}" + (f"  ({q.message})" if q.message and q.message not in text else ""))
    c = out.catalogue
    if c:
        if c.chosen is not None:
            L.append(f"parts   {', '.join(f'{k} = {v}' for k, v in c.chosen.parts.items())}")
            pick = _iso(ver.isotropy_error, d)
            L.append(f"        isotropy error {N(ver.isotropy_error)} with parts vs {N(c.continuous_isotropy_error)}"
                     f" continuous (gap {N(c.chosen.isotropy_error - c.continuous_isotropy_error)})")
            for i, ru in enumerate(c.runners_up, 1):  # never shown better than the pick: a tie within round-off is one
                err = max(_iso(ru.isotropy_error, d), pick)
                L.append(f"        runner-up {i}: {', '.join(ru.parts.values())}: isotropy error {err:.4g} N"
                         + (" (ties the pick)" if err == pick else "")
                         + ("" if ru.meets_requirements else " (fails verification)"))
        else:
            L.append("parts   ")
        n = c.nearest
        L.append(f"        nearest parts to the continuous optimum: {', '.join(n.parts.values())}: "
                 + ("meet every requirement" if n.meets_requirements else f"fail {', '.join(n.failed)}")
                 + " at the continuous optimum's other values"  # the pick may be these parts with others
                 + (f"; closing-ejection free: {'yes' if n.closing_ejection_free else 'no'}" if pair else ""))
        L.append(f"        proof: {c.proof}")
    rd = out.rounding
    if rd:
        grid = " / ".join(fmt(v, k) for v, k in ((rd.precision, "length"), (rd.angle_precision, "angle"))
                          if v is not None)
        if rd.met:
            kind = {m: req.parameter(m).kind for m in rd.moved}
            moved = ", ".join(f"{m} {fmt(a, kind[m])} -> {fmt(b, kind[m])}" for m, (a, b) in rd.moved.items()
                              if kind[m] != "ratio")
            L.append(f"rounded to the {grid} grid ({rd.searched} grid points verified): {moved}; max |f1 - f2| "
                     f"{N(rd.continuous_isotropy_error)} continuous, {N(rd.rounded_isotropy_error)} rounded")
        else:
            L.append(f"rounding to the {grid} grid: {rd.why} ({rd.searched} grid points verified)")
    rb = out.robust
    if rb:
        L.append(f"robust  every hard requirement at the {rb.scenarios} corners of the tolerance box ({rb.tolerances}),"
                 " checked by the worst-case search (robust.* above)")
        if rb.mu_star:
            L.append(f"        {rb.mu_star}")
        if rb.cost_isotropy_error is not None and rb.both_isotropy_exact:
            L.append("        both the robust and the nominal design are exactly isotropic: "
                     "robustness costs no isotropy")
        elif rb.cost_isotropy_error is not None:
            L.append(f"        max |f1 - f2| {N(rb.robust_isotropy_error)} robust vs {N(rb.nominal_isotropy_error)} "
                     f"nominal: robustness costs {N(rb.cost_isotropy_error)} of isotropy")
    for note in out.notes:
        L.append("note: " + note)
    L += ["warning: " + w for w in result.warnings]
    if sim is not None:
        L.append(f"simulation (MuJoCo): {'agrees with the design' if sim.agrees else 'CONTRADICTS the design (see stderr)'}")
        L += ["  " + x for x in simulation_summary(sim).splitlines()]
    return "\n".join(L)


def simulation_summary(rep) -> str:
    """Text of `synth simulate` (a `synth.sim.results.Simulation`): each contact's simulated forces beside
    the model's (eq. (2) for two phalanges), the fates (the distal pair's for n ≥ 3), the grasps."""
    L = [f"MuJoCo {rep.version}: timestep {rep.timestep:g} s, {rep.integrator}, "
         f"settled {1e3 * rep.settle_time_s:.0f} ms per contact, probe radius {fmt(rep.probe_radius, 'length')}"]
    if rep.phalanges > 2:
        L += [_contact_sim_line(i, c) for i, c in enumerate(rep.contacts)]
    elif rep.contacts:
        L.append("contacts        k1        k2    theta2   f1 sim   f1 eq.2   f2 sim   f2 eq.2   rel. diff")
    for c in rep.contacts if rep.phalanges == 2 else ():
        head = f"          {c.k1 * 1e3:7.2f}mm {c.k2 * 1e3:7.2f}mm {math.degrees(c.theta2):7.2f}deg "
        forces = f"{c.f1_sim:8.4g}N {c.f1:8.4g}N {c.f2_sim:8.4g}N {c.f2:8.4g}N "
        tail = (f"{c.rel_diff:9.2g}" if c.holds
                else "opens: " + ", ".join(f"{p} gap {fmt(g, 'length')}" for p, g in c.gap.items()))
        L.append(head + forces + tail + ("" if c.agrees else "   DISAGREES"))
    if rep.worst_rel_diff is not None:
        L.append(f"worst relative force difference {rep.worst_rel_diff:.2g} (tolerance {FORCE_TOL:g})")
    if rep.fates:
        L += _fates_lines(rep.fates, "distal pair fates" if rep.phalanges > 2 else "fates")
    for i, g in enumerate(rep.grasps or ()):
        L += _grasp_lines(i, g) if g.n == 2 else [_indexed_grasp_line(i, g)]
    if rep.video:
        L.append(f"video: {rep.video}")
    return "\n".join(L)


def _contact_sim_line(i: int, c) -> str:
    """One n-phalanx contact check (a `synth.sim.results.ContactSim`) on a line."""
    return (f"contact {i}: model " + ", ".join(f"{f:.6g}" for f in c.forces) + " N; MuJoCo "
            + ", ".join(f"{f:.6g}" for f in c.forces_sim) + f" N: {'agrees' if c.agrees else 'DISAGREES'}"
            + (f" (largest relative difference {c.rel_diff:.1e})" if c.holds else
               f" (phalanges {', '.join(map(str, c.opens))} must come away)"))


def _indexed_grasp_line(i: int, g) -> str:
    """One n-phalanx grasp run (a `synth.sim.results.GraspSim`) on a line."""
    at = ", ".join("-" if k is None else fmt(k, "length") for k in g.k_sim)
    return (f"grasp {i}: cylinder {fmt(g.diameter, 'length')} at ({fmt(g.center[0], 'length')}, "
            f"{fmt(g.center[1], 'length')}): closed from open, at rest after {g.time_s:.3g} s touching "
            f"phalanges {', '.join(map(str, g.touching)) or 'none'} at k = {at}; forces "
            + ", ".join(f"{f:.4g}" for f in g.forces_sim) + " N ("
            + ("the model's wrap: " + ", ".join(f"{f:.4g}" for f in g.forces) + " N" if g.holds else g.reason)
            + f"): {'agrees' if g.agrees else 'DISAGREES'}")


def _fates_lines(f, label: str = "fates") -> list[str]:
    agree = "-" if f.agreement is None else f"{100 * f.agreement:.1f} %"
    L = [f"{label}: {f.starts} starts (seed {f.seed}), the distal contact held along its path; "
         f"{f.boundary_starts} within one cell of a fate boundary set apart; {f.agreeing} of {f.compared} "
         f"others agree with the fate map: {agree}"]
    for name, n in f.physics_differs.items():
        L.append(f"  {n} more are stable by the paper's rule, but the object leaves ({name}): {LEFT_REASONS[name]}")
    if f.physics_differs:
        L.append(f"  agreement where the paper's rules hold: {100 * f.agreement_rules_hold:.1f} %")
    w = max(len(n) for n in f.fates)
    L.append("  analysis \\ simulation  " + "  ".join(f"{n:>{w}}" for n in f.fates))
    for a, row in f.confusion.items():
        L.append(f"  {a:22s}" + "  ".join(f"{row[n]:{w}d}" for n in f.fates))
    return L


def _grasp_lines(i: int, g) -> list[str]:
    L = [f"grasp {i}: cylinder {fmt(g.diameter, 'length')} at ({g.center[0] * 1e3:.4g}, {g.center[1] * 1e3:.4g}) mm: "
         f"{g.outcome} ({GRASP_OUTCOMES[g.outcome]}); touches {' then '.join(g.contact_order) or 'nothing'}"
         + ("" if g.agrees else "   DISAGREES")]
    r, cf = g.rest, g.closed_form
    if g.outcome == "two_contacts":
        L.append(f"  rests at k1 = {fmt(r.k1, 'length')}, k2 = {fmt(r.k2, 'length')}, theta2 = "
                 f"{fmt(r.theta2, 'angle')} (closed form {fmt(cf.k1, 'length')}, {fmt(cf.k2, 'length')}, "
                 f"{fmt(cf.theta2, 'angle')})")
        L.append(f"  f1 = {r.f1:.5g} N, f2 = {r.f2:.5g} N simulated; eq. (2) there {g.f1_analysis:.5g} N, "
                 f"{g.f2_analysis:.5g} N (relative difference {max(g.rel_diff):.2g})")
    else:
        L.append(f"  ends at theta2 = {fmt(r.theta2, 'angle')}, f1 = {r.f1:.4g} N, f2 = {r.f2:.4g} N; where both "
                 f"phalanges would touch eq. (2) gives f1 = {cf.f1:.4g} N, f2 = {cf.f2:.4g} N")
        if g.reason:
            L.append(f"  why: {g.reason}")
    return L


def _q(x, unit: str) -> str:
    return "-" if x is None else quantity(x, unit)


def robust_summary(r) -> str:
    """Text of `synth robust` (a `synth.synthesis.robust.RobustResult`): probabilities, quantiles, the worst case
    and the sensitivities."""

    tols = ", ".join(f"{t.parameter} ±{fmt(t.band, t.kind or BY_NAME[t.parameter].kind)}"
                     + (" (normal)" if t.distribution == "normal" else "") for t in r.tolerances)
    L = [f"tolerances: {tols}", f"{r.samples} samples, {r.sampler}, seed {r.seed}", "",
         "probability over the samples (95 % confidence interval):"]
    for k, p in r.probability.items():
        L.append(f"  {k.replace('_', ' '):28s} {100 * p.probability:6.2f} %  "
                 f"[{100 * p.ci95[0]:.2f}, {100 * p.ci95[1]:.2f}]")
    L += ["", f"{'quantity':26s} {'nominal':>10s} {'p1':>10s} {'p50':>10s} {'p99':>10s}   worst case (min .. max)"]
    for name, q in r.quantities.items():
        u, w = q.unit, q.worst_case
        qs = q.quantiles or (None, None, None)
        L.append(f"{name:26s} {_q(q.nominal, u):>10s} " + " ".join(f"{_q(x, u):>10s}" for x in qs)
                 + f"   {_q(w.lo, u)} .. {_q(w.hi, u)}  ({w.lo_method}"
                 + ("" if w.lo_method == w.hi_method else f" / {w.hi_method}") + ")")
    L += ["", "over the whole tolerance box: " + ", ".join(f"{k.replace('_', ' ')} {'yes' if v else 'NO'}"
                                                       for k, v in r.survives_worst_case.items())]
    L.append("most sensitive (dq/dp x band at the nominal):")
    for m in r.most_sensitive:
        u = r.quantities[m.quantity].unit
        L.append(f"  {m.quantity:24s} <- {m.parameter:22s} {m.scaled_sensitivity:+.4g}" + (f" {u}" if u else ""))
    return "\n".join(L)


def pareto_summary(r, free: list[str]) -> str:
    """Text of `synth pareto` (a `synth.synthesis.pareto.ParetoFront`): the verified non-dominated points, the knee
    and the hypervolume."""

    L = [r.method, f"{len(r.points)} non-dominated verified points ({r.solves} NLP solves, "
         f"{r.iterations} iterations, {r.wall_time_s:.2f} s); * = knee", ""]
    head = [f"{o.name} ({o.sense})" for o in r.objectives] + free
    L.append("  " + "".join(f"{h:>24s}" for h in head))
    for i, p in enumerate(r.points):
        cells = [quantity(p.objectives[o.name], o.unit) for o in r.objectives]
        kinds = [lookup(f, p.design.n, p.design.transmission.kind).kind for f in free]
        cells += [f"{p.value(f):.4g}" if k == "ratio" else fmt(p.value(f), k) for f, k in zip(free, kinds)]
        L.append(("* " if i == r.knee else "  ") + "".join(f"{c:>24s}" for c in cells))
    unit = {o.name: o.unit for o in r.objectives}
    ref = ", ".join(f"{k} {quantity(v, unit[k])}" for k, v in r.reference.items())
    if not r.trade_off:
        L += ["", f"no trade-off between {r.objectives[0].name} and {r.objectives[1].name}: one design is best on both "
              "(the hypervolume of a single point means nothing)"]
    else:
        L += ["", f"hypervolume {r.hypervolume:.6g} against the reference point ({ref}); in the objectives' own units "
              "(N, N·m, m, or none), maximised ones negated"]
    if r.tolerances:
        L.append(f"robust over the tolerance box ({r.tolerances}): every hard requirement holds at every corner of "
                 "the tolerance box, and every point passed the worst-case search over the box; the objectives are "
                 "nominal values")
    return "\n".join(L)
