"""Everything the paper can say about one design, as a JSON-ready dict (SI) and as readable text."""
from __future__ import annotations

import math

from ..analysis.analysis import held_phalanges
from ..analysis.interference import LINK_NAMES
from ..model.errors import SynthError
from ..model.parameters import BY_NAME, design_dict, lookup
from ..model.units import SI, fmt, quantity
from ..sim.results import FORCE_TOL, GRASP_OUTCOMES, LEFT_REASONS


def _transmission_line(d: dict) -> str:
    if d["transmission"] == "tendon":
        return (f"tendon   r1 = {fmt(d['proximal_pulley_radius'], 'length')}, "
                f"r2 = {fmt(d['distal_pulley_radius'], 'length')} (r2/r1 = {d['pulley_ratio']:.6g})")
    return (f"linkage  a = {fmt(d['crank_length'], 'length')}, b = {fmt(d['coupler_length'], 'length')}, "
            f"c = {fmt(d['output_length'], 'length')}, psi = {fmt(d['output_angle'], 'angle')}, "
            f"mode {d['assembly_mode']}")


def _spring_line(d: dict) -> str:
    """The spring (left out when there is none) and the actuation torque."""
    spring = (f"spring   ks = {fmt(d['spring_stiffness'], 'stiffness')}, neutral "
              f"{fmt(d['spring_neutral_angle'], 'angle')};  " if d["spring_stiffness"] > 0 else "no spring;  ")
    return spring + f"Ta = {fmt(d['actuation_torque'], 'torque')}"


def chain_design_lines(d: dict) -> list[str]:
    """The lines of an n-phalanx design (its JSON): lengths and limits, transmission, springs."""
    n = d["phalanges"]
    L = [f"finger   {n} phalanges, l = " + ", ".join(fmt(x, "length") for x in d["lengths"])
         + ("" if d["limits"] is None else "; joints 2..n within " + ", ".join(
             "free" if x is None else f"{fmt(x[0], 'angle')}..{fmt(x[1], 'angle')}" for x in d["limits"]))]
    j1 = d["joint1"]
    if j1["limits"] is not None:
        L[-1] += f"; joint 1 within {fmt(j1['limits'][0], 'angle')}..{fmt(j1['limits'][1], 'angle')}"
    if d["transmission"] == "tendon":
        L.append("tendon   pulley radii r = " + ", ".join(fmt(x, "length") for x in d["pulley_radii"]))
    else:
        L.append(f"linkage  a cascade of {n - 1} four-bars: " + "; ".join(
            f"a {fmt(s['crank_length'], 'length')}, b {fmt(s['coupler_length'], 'length')}, "
            f"c {fmt(s['output_length'], 'length')}, psi {fmt(s['output_angle'], 'angle')}, {s['assembly_mode']}"
            for s in d["stages"]))
    if any(d["spring_stiffness"]):
        L.append("springs  ks = " + ", ".join(fmt(x, "stiffness") for x in d["spring_stiffness"]) + "; neutral "
                 + ", ".join(fmt(x, "angle") for x in d["spring_neutral_angle"]))
    if j1["spring_stiffness"] > 0:
        L.append(f"joint 1  spring ks = {fmt(j1['spring_stiffness'], 'stiffness')}, neutral "
                 f"{fmt(j1['spring_neutral_angle'], 'angle')} (theta1 enters the forces)")
    return L


def chain_summary(r: dict) -> str:
    """Text of `synth analyze` for a finger of n phalanges, from its JSON."""
    d = r["design"]
    n = d["phalanges"]
    j1 = d["joint1"]
    L = chain_design_lines(d)
    L.append(f"actuation torque {fmt(d['actuation_torque'], 'torque')}")
    for i, c in enumerate(r["contacts"]):
        L.append("")
        L.append(f"contact {i}: k = " + ", ".join(fmt(x, "length") for x in c["k"]) + "; theta = "
                 + ", ".join(fmt(x, "angle") for x in c["theta"][0 if j1["spring_stiffness"] > 0 else 1:]))
        L.append("  forces  " + ", ".join(f"f{j + 1} = {f:.4g} N" for j, f in enumerate(c["forces"])))
        kap = "-" if c["kappa"] is None else f"{c['kappa']:.4g}"
        L.append(f"  isotropy error {c['isotropy_error']:.4g} N, kappa {kap}"
                 + (f"; loses contact on phalanx {', '.join(map(str, c['loses_contact']))}" if c["loses_contact"] else ""))
        if c["isotropic_pulley_radii"] is not None:
            L.append("  isotropic here with r = " + ", ".join(fmt(x, "length") for x in c["isotropic_pulley_radii"]))
    b = r.get("box")
    if b is not None:
        L.append("")
        L.append(f"box (15) for {n} phalanges, {b['points']} situations: every force > 0 on "
                 f"{100 * b['all_positive']:.1f} %; "
                 + ("no situation has every force > 0, so no kappa" if b["kappa_mean"] is None else
                    f"kappa max {b['kappa_max']:.4g}, min {b['kappa_min']:.4g}, mean {b['kappa_mean']:.4g}")
                 + ("" if b["closes"] == 1 else f" (of the {100 * b['closes']:.1f} % where every four-bar stage closes)"))
        L.append("  force <= 0 on " + ", ".join(f"phalanx {j + 1}: {100 * x:.1f} %"
                                                 for j, x in enumerate(b["loses_contact"])))
        L.append("  first to lose contact " + ", ".join(f"phalanx {j + 1}: {100 * x:.1f} %"
                                                        for j, x in enumerate(b["first_to_lose"])))
    pair = r["distal_pair"]
    L.append("")
    if "mu_star" in pair:
        q = pair["mu_star_parts"]
        L.append(f"distal pair ({held_phalanges(n)} held, the object on phalanx {n} only): mu* {pair['mu_star']:.4f} "
                 f"(closing-ejection {q['closing_ejection']:.4f}, opening-ejection {q['opening_ejection']:.4f}, "
                 f"never settles {q['never_settles']:.4f})")
        e = pair["equilibrium_curve_max"]
        L.append(f"  closing-ejection {'free' if pair['closing_ejection_free'] else 'possible'} (max e = "
                 + ("-" if e is None else f"{fmt(e, 'length')} at theta{n} {fmt(pair['equilibrium_curve_max_theta'], 'angle')}")
                 + f", l{n} = {fmt(pair['distal_length'], 'length')}); opening-ejection "
                 + ("prevented by the limit" if pair["opening_ejection_prevented_by_limit"] else
                    f"not prevented by a limit (theta{n}_min < 0 or none)"))
    else:
        L.append(f"distal pair mu*: not defined ({pair['not_defined']})")
    L.append("not covered for n phalanges: " + "; ".join(r["not_covered"]))
    return "\n".join(L)


def chain_key_numbers(r: dict) -> list[tuple[str, str, str]]:
    """(name, value, what it means) rows of an n-phalanx finger's report, in display units, from its JSON."""
    d = r["design"]
    n = d["phalanges"]
    rows = [("phalanges n", str(n), "joint 1 at the palm"),
            ("lengths l1..ln", ", ".join(fmt(x, "length") for x in d["lengths"]), "palm side first")]
    if d["transmission"] == "tendon":
        rows.append(("pulley radii r1..rn", ", ".join(fmt(x, "length") for x in d["pulley_radii"]),
                     "one tendon; c_i = r_i/r1"))
    else:
        for i, s in enumerate(d["stages"]):
            rows.append((f"stage {i + 1} a, b, c, psi", f"{fmt(s['crank_length'], 'length')}, "
                         f"{fmt(s['coupler_length'], 'length')}, {fmt(s['output_length'], 'length')}, "
                         f"{fmt(s['output_angle'], 'angle')}", f"four-bar on phalanx {i + 1}, drives joint {i + 2}, "
                         f"{s['assembly_mode']}"))
    if any(d["spring_stiffness"]) or d["joint1"]["spring_stiffness"] > 0:
        ks = [d["joint1"]["spring_stiffness"], *d["spring_stiffness"]]
        rows.append(("springs ks1..ksn", ", ".join(fmt(x, "stiffness") for x in ks), "torsion springs, per joint"))
    rows.append(("actuation torque Ta", fmt(d["actuation_torque"], "torque"), "at joint 1"))
    for i, c in enumerate(r["contacts"]):
        kap = "-" if c["kappa"] is None else f"{c['kappa']:.3g}"
        rows.append((f"contact {i}", ", ".join(f"{f:.4g}" for f in c["forces"]) + " N",
                     f"f1..fn; isotropy error {c['isotropy_error']:.3g} N, kappa {kap}"))
    b = r.get("box")
    if b is not None:
        rows.append(("box (15): every force > 0", f"{100 * b['all_positive']:.1f} %", f"of {b['points']} situations"))
        if b["kappa_mean"] is not None:
            rows.append(("kappa max / mean", f"{b['kappa_max']:.3g} / {b['kappa_mean']:.3g}",
                         "(max f - min f)/f_n where every force > 0; 0 = isotropic"))
    p = r["distal_pair"]
    if "mu_star" in p:
        rows.append(("distal pair mu*", f"{p['mu_star']:.4f}", f"{held_phalanges(n)} held, the object on phalanx "
                     f"{n} only: stable share of its grasp-state plane"))
    return rows


def chain_checks(r: dict) -> list[tuple[str, bool, str, str]]:
    """(check, met, value, bound) of an n-phalanx finger's analysis: each contact held (every force > 0) and the
    distal pair's ejection rules."""
    out = [(f"contact {i}: every force > 0", min(c["forces"]) > 0, f"min {min(c['forces']):.4g} N", "> 0 N")
           for i, c in enumerate(r["contacts"])]
    p, n = r["distal_pair"], r["design"]["phalanges"]
    if "mu_star" in p:
        e = p["equilibrium_curve_max"]
        out.append(("distal pair closing-ejection free", p["closing_ejection_free"], "-" if e is None else
                    fmt(e, "length"), f"< l{n} = {fmt(p['distal_length'], 'length')}"))
        out.append(("distal pair opening-ejection prevented", p["opening_ejection_prevented_by_limit"],
                    "-" if p["theta_limits"] is None else fmt(p["theta_limits"][0], "angle"), f"theta{n}_min >= 0"))
    return out


def chain_simulation_summary(r: dict, label: str = "contact") -> str:
    """Text of `synth simulate` for a finger of n phalanges, from its JSON; each situation named ``label`` i."""
    L = []
    for i, c in enumerate(r["contacts"]):
        verdict = "agrees" if c["agrees"] else "DISAGREES"
        L.append(f"{label} {i}: model " + ", ".join(f"{f:.6g}" for f in c["forces"]) + " N; MuJoCo "
                 + ", ".join(f"{f:.6g}" for f in c["forces_sim"]) + f" N: {verdict}"
                 + (f" (largest relative difference {c['rel_diff']:.1e})" if c["holds"] else
                    f" (phalanges {', '.join(map(str, c['opens']))} must come away)"))
    for i, g in enumerate(r.get("grasps", [])):
        sim = ", ".join("-" if k is None else fmt(k, "length") for k in g["k_sim"])
        L.append(f"grasp {i}: cylinder {fmt(g['diameter'], 'length')} at ({fmt(g['center'][0], 'length')}, "
                 f"{fmt(g['center'][1], 'length')}): closed from open, at rest after {g['time_s']:.3g} s touching "
                 f"phalanges {', '.join(map(str, g['touching'])) or 'none'} at k = {sim}; forces "
                 + ", ".join(f"{f:.4g}" for f in g["forces_sim"]) + " N ("
                 + ("the model's wrap: " + ", ".join(f"{f:.4g}" for f in g["forces"]) + " N" if g["holds"]
                    else g["reason"]) + f"): {'agrees' if g['agrees'] else 'DISAGREES'}")
    f = r.get("distal_pair_fates")
    if f is not None:
        share = "-" if f["agreement_rules_hold"] is None else f"{100 * f['agreement_rules_hold']:.1f} %"
        L.append(f"distal pair fates: {f['agreeing']} of {f['compared']} starts away from a boundary agree with the "
                 f"fate map ({share} counting named physical limits); {f['boundary_starts']} boundary starts")
    return "\n".join(L)


def summary(r: dict) -> str:
    """Text of `synth analyze` from its JSON: :func:`pair_summary` (2 phalanges) or :func:`chain_summary`."""
    return chain_summary(r) if "not_covered" in r else pair_summary(r)


def pair_summary(r: dict) -> str:
    """Text of `synth analyze` from its JSON."""
    d = r["design"]
    L = []
    lim = ("full circle" if d["theta2_min"] is None
           else f"{fmt(d['theta2_min'], 'angle')} .. {fmt(d['theta2_max'], 'angle')}")
    L.append(f"finger   l1 = {fmt(d['proximal_length'], 'length')}, l2 = {fmt(d['distal_length'], 'length')}, "
             f"theta2 {lim}")
    L.append(_transmission_line(d))
    if r["allowed_theta2"] is not None:
        L.append("reaches  theta2 in " + ", ".join(f"[{fmt(a, 'angle')}, {fmt(b, 'angle')}]"
                                                  for a, b in r["allowed_theta2"]))
    L.append(_spring_line(d))
    p = r["mu_star_parts"]
    L.append("")
    L.append(f"mu*      {r['mu_star']:.4f}   (closing-ejection {p['closing_ejection']:.4f}, "
             f"opening-ejection {p['opening_ejection']:.4f}, never settles {p['never_settles']:.4f})")
    e = r["equilibrium_curve_max"]
    L.append(f"closing-ejection free: {'yes' if r['closing_ejection_free'] else 'NO'}   "
             f"(max e(theta2) = {'none on the phalanx' if e is None else fmt(e, 'length')}, "
             f"l2 = {fmt(d['distal_length'], 'length')})")
    L.append(f"opening-ejection prevented by a lower limit >= 0: "
             f"{'yes' if r['opening_ejection_prevented_by_limit'] else 'no'}")
    L += _build_lines(r)
    k = r["kappa"]
    L.append("")
    if k is None:
        L.append("kappa: the default box (15) lies where the linkage cannot close; give a [kappa_box] within its arcs")
        return "\n".join(L + _contact_lines(r) + _warning_lines(r))
    b = k["box"]
    L.append(f"kappa over box k1 {fmt(b['k1'][0], 'length')}..{fmt(b['k1'][1], 'length')}, "
             f"k2 {fmt(b['k2'][0], 'length')}..{fmt(b['k2'][1], 'length')}, "
             f"theta2 {fmt(b['theta2'][0], 'angle')}..{fmt(b['theta2'][1], 'angle')} ({b['points']}^3 points):")
    if k["max"] is None:
        L.append("  no situation in the box has both forces positive")
    else:
        L.append(f"  max {k['max']:.4f}, min {k['min']:.4g}, mean {k['mean']:.4f} (where f1, f2 > 0)")
    L.append(f"  some force <= 0 in {100 * k['negative_force_fraction']:.2f}% of the box; "
             f"|f1/f2 - 1| <= {k['tolerance']:g} in {100 * k['tolerance_band_fraction']:.2f}%")
    return "\n".join(L + _contact_lines(r) + _warning_lines(r))


def _build_lines(r: dict) -> list[str]:
    """Transmission angle, actuator force and clearance, as `synth analyze` prints them."""
    L = []
    g = r.get("transmission_angle")
    if g is not None:
        L.append(f"transmission angle at B {fmt(g['min'], 'angle')} .. {fmt(g['max'], 'angle')} over the range "
                 "(four-bar; 40 .. 140 deg is the usual rule, 90 deg best)")
    if "tendon_tension" in r:
        L.append(f"tendon tension Ta/r1 = {r['tendon_tension']:.4g} N (the actuator's pull)")
    elif r.get("actuator_force") is not None:
        L.append(f"crank pin force Ta/a = {r['actuator_force']:.4g} N")
    c = r.get("clearance")
    if c is not None:
        parts = [] if c["palm"] is None else [f"palm {fmt(c['palm'], 'length')} ({LINK_NAMES[c['palm_link']]})"]
        parts += [f"object {i} {'-' if d is None else fmt(d, 'length')} ({LINK_NAMES.get(link, link)})"
                  for i, (d, link) in enumerate(zip(c["objects"], c["object_links"]))]
        L.append("clearance " + ", ".join(parts) + " (least distance of a link; < 0 crosses)")
    return L


def _warning_lines(r: dict) -> list[str]:
    return ([""] + [f"warning: {w}" for w in r["warnings"]]) if r.get("warnings") else []


def key_numbers(r: dict) -> list[tuple[str, str, str]]:
    """(name, value, what it means) rows of the report's table, in display units, from `synth analyze`'s JSON."""
    d = r["design"]
    rows = [("proximal length l1", fmt(d["proximal_length"], "length"), ""),
            ("distal length l2", fmt(d["distal_length"], "length"), "")]
    if d["transmission"] == "tendon":
        rows += [("pulley radii r1, r2", f"{fmt(d['proximal_pulley_radius'], 'length')}, "
                                         f"{fmt(d['distal_pulley_radius'], 'length')}", "pitch radii"),
                 ("pulley ratio r2/r1", f"{d['pulley_ratio']:.4g}", "alpha; the transmission ratio is R = -alpha")]
    else:
        rows += [("crank a, coupler b", f"{fmt(d['crank_length'], 'length')}, {fmt(d['coupler_length'], 'length')}", ""),
                 ("output c, angle psi", f"{fmt(d['output_length'], 'length')}, {fmt(d['output_angle'], 'angle')}", ""),
                 ("assembly mode", d["assembly_mode"], "the side of O->B that A lies on")]
    if d["spring_stiffness"] > 0:
        rows.append(("spring ks, neutral", f"{fmt(d['spring_stiffness'], 'stiffness')}, "
                                           f"{fmt(d['spring_neutral_angle'], 'angle')}", "torsion spring at O1"))
    rows.append(("actuation torque Ta", fmt(d["actuation_torque"], "torque"), "at the proximal joint O"))
    if "tendon_tension" in r:
        rows.append(("tendon tension", f"{r['tendon_tension']:.4g} N", "Ta/r1: what the actuator pulls"))
    elif r.get("actuator_force") is not None:
        rows.append(("crank pin force", f"{r['actuator_force']:.4g} N", "Ta/a at the crank pin A"))
    g = r.get("transmission_angle")
    if g is not None:
        rows.append(("transmission angle", f"{fmt(g['min'], 'angle')} .. {fmt(g['max'], 'angle')}",
                     "at B over the range; 90 deg best, 40..140 deg usual"))
    rows.append(("theta2 range", "full circle" if d["theta2_min"] is None else
                 f"{fmt(d['theta2_min'], 'angle')} .. {fmt(d['theta2_max'], 'angle')}", "distal joint limits"))
    p = r["mu_star_parts"]
    rows += [("mu*", f"{r['mu_star']:.4f}", "stable share of the grasp-state plane (eq. 17); 1 is best"),
             ("  closing / opening", f"{p['closing_ejection']:.4f} / {p['opening_ejection']:.4f}",
              "shares ejected while closing / opening"),
             ("closing-ejection free", "yes" if r["closing_ejection_free"] else "NO",
              "f1 >= 0 at the fingertip over the range (eq. 19)")]
    k = r["kappa"]
    if k is not None and k["max"] is not None:
        rows.append(("kappa max / mean", f"{k['max']:.3g} / {k['mean']:.3g}",
                     "|f2 - f1|/f2 (eq. 14) over box (15) where f1, f2 > 0; 0 = isotropic"))
    if r["contacts"]:
        iso = max(abs(c["f1_minus_f2"]) for c in r["contacts"])
        rows.append(("isotropy error", f"{iso:.4g} N", "max |f1 - f2| over the contacts; 0 = isotropic"))
    c = r.get("clearance")
    if c is not None:
        least = min(v for v in [c["palm"], *c["objects"]] if v is not None)
        rows.append(("clearance", fmt(least, "length"), "least distance of a link to the palm or an object; < 0 crosses"))
    return rows


def analysis_checks(r: dict) -> list[tuple[str, bool, str, str]]:
    """(check, met, value, bound) of a finger file's analysis, for a report without a requirements file: each
    contact held (both forces > 0), closing-ejection, clearance and the transmission-angle rule."""
    out = [(f"contact {i}: f1, f2 > 0", c["f1"] > 0 and c["f2"] > 0, f"{c['f1']:.4g} N, {c['f2']:.4g} N", "> 0 N")
           for i, c in enumerate(r["contacts"])]
    e = r["equilibrium_curve_max"]
    out.append(("closing-ejection free", r["closing_ejection_free"], "-" if e is None else fmt(e, "length"),
                f"< l2 = {fmt(r['design']['distal_length'], 'length')}"))
    c = r.get("clearance")
    if c is not None:
        least = min(v for v in [c["palm"], *c["objects"]] if v is not None)
        out.append(("links clear of palm and objects", least >= 0, fmt(least, "length"), ">= 0 mm"))
    g = r.get("transmission_angle")
    if g is not None:
        out.append(("transmission angle 40..140 deg", g["min"] >= math.radians(40) and g["max"] <= math.radians(140),
                    f"{fmt(g['min'], 'angle')} .. {fmt(g['max'], 'angle')}", "40 .. 140 deg"))
    return out


def design_checks(res: dict) -> list[tuple[str, bool, str, str]]:
    """(requirement, met, value, bound) of `synth design`'s JSON, in words and display units."""
    out = []
    for name, q in res["requirements"].items():
        value = "-" if q.get("value") is None else quantity(q["value"], q.get("unit", ""))
        bound = "" if "comparison" not in q else f"{q['comparison']} {quantity(q['required'], q.get('unit', ''))}"
        out.append((f"{name}" + ("" if q.get("hard", True) else " (soft)") + f": {check_text(name, q)}", bool(q["met"]),
                    value, bound))
    return out


def _contact_lines(r: dict) -> list[str]:
    L = []
    if r["contacts"]:
        L.append("")
        L.append("contacts        k1        k2    theta2        f1        f2     kappa")
        for c in r["contacts"]:
            kap = "-" if c["kappa"] is None else f"{c['kappa']:.4f}"
            L.append(f"          {c['k1'] * 1e3:7.2f}mm {c['k2'] * 1e3:7.2f}mm {math.degrees(c['theta2']):7.2f}deg "
                     f"{c['f1']:8.4g}N {c['f2']:8.4g}N {kap:>9}")
    return L


def _bound_json(b: dict) -> dict:
    return {"parameter": b["parameter"], "bound": b["bound"], "value": b["value"],
            "unit": "" if b["kind"] == "ratio" else SI[b["kind"]]}


def _objective_si(req, ver) -> dict | None:
    """The objective as verified, in SI, beside the solver's scaled value (``objective``)."""
    if req.objective == "max_mu_star":
        return None if ver.mu_star is None else {"name": "mu*", "value": ver.mu_star, "unit": ""}
    if not math.isfinite(ver.isotropy_error):
        return None
    return {"name": "max |f1 - f2| over the targets", "value": ver.isotropy_error, "unit": "N"}


def outcome_dict(req, out) -> dict:
    """The JSON of `synth design` (SI)."""
    r = out.result
    ver = out.verification
    req = out.req or req
    try:
        design = design_dict(req.design(r.x))
    except SynthError:  # an unbuildable point is reported by verification
        design = None
    return {
        "success": out.success,
        "message": out.message or ("every hard requirement is met" if out.success else ""),
        "design": design,
        "solver": r.solver,
        "status": r.status,
        "iterations": r.n_iter,
        "wall_time_s": r.wall_time_s,
        "objective": r.objective,
        "objective_si": _objective_si(req, ver),
        "solver_max_violation": r.max_violation,
        "attempts": [{"solver": a.solver, "status": a.status, "success": a.success, "iterations": a.n_iter,
                      "wall_time_s": a.wall_time_s, "objective": a.objective, "max_violation": a.max_violation}
                     for a in out.attempts],
        **({"isotropy": out.isotropy.to_dict()} if out.isotropy else {}),
        "active_bounds": [_bound_json(b) for b in req.at_bounds(r.x)] if design is not None else [],
        "verification": ver.to_dict(),
        "requirements": {k: c.to_dict() for k, c in ver.requirements.items()},
        "notes": out.notes,
        **({"catalogue": out.catalogue.to_dict()} if out.catalogue else {}),
        **({"robust": out.robust.to_dict()} if out.robust else {}),
        **({"rounding": out.rounding.to_dict()} if out.rounding else {}),
    }


def _bound_advice(b: dict) -> str:
    """What a designer can do about a parameter at its bound; never past a physical limit."""
    if b["bound"] == "min" and b["value"] <= 0:
        return "it cannot go lower: no spring is the softest"
    if b["bound"] == "min" and b["parameter"] != "spring_neutral_angle" and b["unit"] == "m":
        return "the optimum would be smaller: lower its min if the part can be smaller"
    return "the optimum would go further: widen it if the part allows"


def check_text(name: str, c: dict) -> str:
    """One requirement of `synth design` in words, e.g. "3 target contacts, all on the phalanges"."""
    met = c["met"]
    if name == "contact":
        n, on = int(c["required"]), int(c["value"])
        return (f"{n} target contact{'s' * (n != 1)}, all on the phalanges and within the limits" if met else
                f"{on} of {n} target contacts on the phalanges and within the limits")
    if name.endswith("linkage.assembly"):
        return ("the linkage closes over the whole range" if met else
                f"the linkage cannot close over {fmt(c['value'], 'angle')} of the range")
    if name.endswith("forces.min") and c["comparison"] == ">":
        return f"every contact force > 0: the least is {quantity(c['value'], 'N')}"
    if name.endswith("forces.min"):
        return f"every contact force >= {quantity(c['required'], 'N')}: the least is {quantity(c['value'], 'N')}"
    if name.endswith("forces.max"):
        return f"every contact force <= {quantity(c['required'], 'N')}: the largest is {quantity(c['value'], 'N')}"
    if name.endswith("stability.closing_ejection_free") and c.get("value_is") == "max e(theta2) on the phalanx":
        return (f"free of closing-ejection: the equilibrium curve reaches {quantity(c['value'], 'm')}, below the "
                f"fingertip at l2 = {quantity(c['required'], 'm')}")
    if name == "objective.isotropy":
        return (f"f1 = f2 at every target (max |f1 - f2| = {c['value']:.3g} N)" if met else
                f"f1 = f2 not met exactly: max |f1 - f2| = {quantity(c['value'], 'N')} (soft: reported, not enforced)")
    if "comparison" not in c:
        return c.get("message", "")
    val = "-" if c.get("value") is None else quantity(c["value"], c["unit"])
    return f"{val} {c['comparison']} {quantity(c['required'], c['unit'])}"


def outcome_summary(res: dict, sim=None) -> str:
    """Text of `synth design` from its JSON, with the MuJoCo check ``sim`` (a :class:`synth.sim.results.Simulation`)
    when it ran."""
    iso = res.get("isotropy", {})
    inexact = bool(iso) and not iso.get("exact", True)
    L = [("DESIGN MEETS EVERY HARD REQUIREMENT" + ("; f1 = f2 is NOT met exactly (see isotropy below)"
                                                  if inexact else "") if res["success"] else "NO DESIGN: " + res["message"])]
    d = res["design"]
    if d is not None and "phalanges" in d:
        L += chain_design_lines(d) + [f"actuation torque {fmt(d['actuation_torque'], 'torque')}"]
    elif d is not None:
        L.append(f"l1 = {fmt(d['proximal_length'], 'length')}, l2 = {fmt(d['distal_length'], 'length')}")
        L.append(_transmission_line(d))
        L.append(_spring_line(d))
    for b in res["active_bounds"]:
        L.append(f"at a bound: {b['parameter']} = {quantity(b['value'], b['unit'])} (its {b['bound']}; "
                 + _bound_advice(b) + ")")
    L.append(f"solver  {res['solver']}: {res['status']}, {res['iterations']} iterations, "
             f"{1e3 * res['wall_time_s']:.1f} ms")
    v = res["verification"]
    if "targets" in v:
        L.append("verified by the analysis core:")
        for i, t in enumerate(v["targets"]):
            if "forces" in t:
                L.append(f"  target {i}: k = " + ", ".join(fmt(x, "length") for x in t["k"]) + "; theta = "
                         + ", ".join(fmt(x, "angle") for x in t["theta"][1:]) + ": "
                         + ", ".join(f"f{j + 1} = {x:.5g} N" for j, x in enumerate(t["forces"])))
            else:
                L.append(f"  target {i}: k1 = {fmt(t['k1'], 'length')}, k2 = {fmt(t['k2'], 'length')}, "
                         f"theta2 = {fmt(t['theta2'], 'angle')}: f1 = {t['f1']:.5g} N, f2 = {t['f2']:.5g} N")
        mu = v["mu_star"]
        if d is not None and "phalanges" in d:
            L.append(f"  isotropy error (worst target, max f - min f) = {v['isotropy_error']:.3g} N; "
                     f"worst constraint violation {v['max_violation']:.2g}")
        else:
            L.append(f"  max |f1 - f2| = {v['isotropy_error']:.3g} N; mu* = {'-' if mu is None else f'{mu:.4f}'}; "
                     f"closing-ejection free: {'yes' if v['closing_ejection_free'] else 'no'}; "
                     f"worst constraint violation {v['max_violation']:.2g}")
    if inexact:
        L.append("isotropy: " + iso["reason"])
        L.append("          chosen: " + iso["fallback"])
    for name, q in res["requirements"].items():
        mark = "ok " if q["met"] else ("-- " if not q.get("hard", True) else "NO ")
        text = check_text(name, q)
        L.append(f"  [{mark}] {name}: {text}" + (f"  ({q['message']})" if "message" in q and q["message"] not in text
                                                  else ""))
    c = res.get("catalogue")
    if c:
        L.append(f"parts   {', '.join(f'{k} = {v}' for k, v in c.get('parts', {}).items())}")
        if "gap_isotropy_error" in c:
            L.append(f"        isotropy error {v['isotropy_error']:.4g} N with parts vs {c['continuous']['isotropy_error']:.4g}"
                     f" N continuous (gap {c['gap_isotropy_error']:.4g} N)")
        for i, ru in enumerate(c.get("runners_up", []), 1):
            L.append(f"        runner-up {i}: {', '.join(ru['parts'].values())}: isotropy error "
                     f"{ru['isotropy_error']:.4g} N" + ("" if ru["meets_requirements"] else " (fails verification)"))
        n = c["nearest_parts"]
        L.append(f"        nearest parts to the continuous optimum: {', '.join(n['parts'].values())}: "
                 + ("meet every requirement" if n["meets_requirements"] else f"fail {', '.join(n['failed'])}")
                 + f"; closing-ejection free: {'yes' if n['closing_ejection_free'] else 'no'}")
        L.append(f"        proof: {c['proof']}")
    rd = res.get("rounding")
    if rd:
        grid = " / ".join(fmt(v, k) for v, k in ((rd["precision"], "length"), (rd["angle_precision"], "angle"))
                          if v is not None)
        if rd["met"]:
            moved = ", ".join(f"{n} {fmt(m['continuous'], BY_NAME[n].kind)} -> {fmt(m['rounded'], BY_NAME[n].kind)}"
                              for n, m in rd["moved"].items() if BY_NAME[n].kind != "ratio")
            L.append(f"rounded to the {grid} grid ({rd['searched']} grid points verified): {moved}; max |f1 - f2| "
                     f"{rd['continuous_isotropy_error']:.4g} N continuous, {rd['rounded_isotropy_error']:.4g} N rounded")
        else:
            L.append(f"rounding to the {grid} grid: {rd['why']} ({rd['searched']} grid points verified)")
    rb = res.get("robust")
    if rb:
        L.append(f"robust  every hard requirement at the {rb['scenarios']} corners of the tolerance box ({rb['tolerances']}),"
                 " checked by the worst-case search (robust.* above)")
        if "mu_star" in rb:
            L.append(f"        {rb['mu_star']}")
        if rb.get("both_isotropy_exact"):
            L.append("        both the robust and the nominal design are exactly isotropic: "
                     "robustness costs no isotropy")
        elif "cost_isotropy_error" in rb:
            L.append(f"        max |f1 - f2| {rb['robust_isotropy_error']:.4g} N robust vs {rb['nominal_isotropy_error']:.4g} N "
                     f"nominal: robustness costs {rb['cost_isotropy_error']:.4g} N of isotropy")
    for n in res["notes"]:
        L.append("note: " + n)
    if sim is not None:
        L.append(f"simulation (MuJoCo): {'agrees with the design' if sim.agrees else 'CONTRADICTS the design (see stderr)'}")
        L += ["  " + x for x in simulation_summary(sim).splitlines()]
    return "\n".join(L)


def simulation_summary(rep) -> str:
    """Text of `synth simulate` (a :class:`synth.sim.results.Simulation`): each contact's simulated forces beside
    eq. (2), the fates, the grasps."""
    L = [f"MuJoCo {rep.version}: timestep {rep.timestep:g} s, {rep.integrator}, "
         f"settled {1e3 * rep.settle_time_s:.0f} ms per contact, probe radius {fmt(rep.probe_radius, 'length')}"]
    if rep.contacts:
        L.append("contacts        k1        k2    theta2   f1 sim   f1 eq.2   f2 sim   f2 eq.2   rel. diff")
    for c in rep.contacts:
        head = f"          {c.k1 * 1e3:7.2f}mm {c.k2 * 1e3:7.2f}mm {math.degrees(c.theta2):7.2f}deg "
        forces = f"{c.f1_sim:8.4g}N {c.f1:8.4g}N {c.f2_sim:8.4g}N {c.f2:8.4g}N "
        tail = (f"{c.rel_diff:9.2g}" if c.holds
                else "opens: " + ", ".join(f"{p} gap {fmt(g, 'length')}" for p, g in c.gap.items()))
        L.append(head + forces + tail + ("" if c.agrees else "   DISAGREES"))
    if rep.worst_rel_diff is not None:
        L.append(f"worst relative force difference {rep.worst_rel_diff:.2g} (tolerance {FORCE_TOL:g})")
    if rep.fates:
        L += _fates_lines(rep.fates)
    for i, g in enumerate(rep.grasps or ()):
        L += _grasp_lines(i, g)
    if rep.video:
        L.append(f"video: {rep.video}")
    return "\n".join(L)


def _fates_lines(f) -> list[str]:
    agree = "-" if f.agreement is None else f"{100 * f.agreement:.1f} %"
    L = [f"fates: {f.starts} starts (seed {f.seed}), the distal contact held along its path; "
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
    """Text of `synth robust` (a :class:`synth.synthesis.robust.RobustResult`): probabilities, quantiles, the worst case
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
    """Text of `synth pareto` (a :class:`synth.synthesis.pareto.ParetoFront`): the verified non-dominated points, the knee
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
              "(N, m, or none), maximised ones negated"]
    if r.tolerances:
        L.append(f"robust over the tolerance box ({r.tolerances}): every hard requirement holds at every corner of "
                 "the tolerance box, and every point passed the worst-case search over the box; the objectives are "
                 "nominal values")
    return "\n".join(L)
