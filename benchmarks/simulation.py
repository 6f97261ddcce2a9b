"""MuJoCo against the analysis: contact forces, fates, a per-ψ fate sweep and the fates' sensitivity to settings.

Three sections, each printed as a table with its figures:

1. Forces and fates on four fingers: 20 contact situations (5 per finger) against eq. (2) and 200
   fate starts per finger against the fate map. The fingers are problems/ examples and designs
   that `synth design` returns, one of each kind: tendon, tendon + spring, linkage, linkage + spring.
2. Per-ψ fate sweep: four-bars with output angle ψ = 100..165 deg (step 5), both assembly modes,
   with and without a spring, built on the four-bar of tests/data/fourbar_psi156.toml (ψ = 156 deg,
   mode right, with the spring: the reproducer of a bug report), then every finger file in problems/.
3. Sensitivity: the same seeded starts on three fingers with the fate model's arbitrary settings
   (damping ratio, mass scale) at nominal and tenfold either way; each start's simulated fate is
   compared with the nominal run's. The claim is that nothing moves.

The reference is the analysis core in the same run (eq. (2) for the forces, the fate map for the
fates), timed beside the simulation.

    python benchmarks/simulation.py [--fates N] [--sweep-fates N] [--sensitivity-starts N] [--seed S]
                                    [--quick] [--only forces|sweep|sensitivity ...]
    (pip install -e '.[sim]')
"""
from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

import numpy as np

from synth import Design, Finger, Linkage, Spring
from synth.analysis.stability import DEFAULT_RESOLUTION, classify, mu_star
from synth.files.finger_file import Contact, load_analysis
from synth.files.requirements_file import load_requirements
from synth.model.errors import CannotAssemble, InputError
from synth.model.transmissions.linkage import describe_arcs
from synth.sim import mujoco as sm
from synth.synthesis.synthesize import synthesize

ROOT = Path(__file__).resolve().parents[1]
DEG = math.pi / 180
AIM = 0.98


def designed(name: str):
    req = load_requirements(ROOT / "problems" / name)
    out = synthesize(req)
    assert out.success, out.message
    return (out.req or req).design(out.result.x)


def fingers():
    return {
        "tendon (fig5_tendon.toml, full range)": load_analysis(ROOT / "problems/fig5_tendon.toml").design,
        "tendon + spring (synth design design_catalogue_tendon.toml)": designed("design_catalogue_tendon.toml"),
        "linkage (synth design design_linkage_iop.toml)": designed("design_linkage_iop.toml"),
        "linkage + spring (linkage_spring.toml)": load_analysis(ROOT / "problems/linkage_spring.toml").design,
    }


def situations(design, n: int, rng) -> list[Contact]:
    """n seeded contact situations on the phalanges where eq. (2) gives f1, f2 > 0."""
    lo, hi = design.finger.span()
    out = []
    while len(out) < n:
        k1, k2 = rng.uniform(0.15, 0.9) * design.l1, rng.uniform(0.15, 0.9) * design.l2
        th = rng.uniform(max(lo, 0.0), min(hi, math.radians(100)))
        if not design.allowed(th):
            continue
        f1, f2 = design.forces(k1, k2, th)
        if f1 > 0.05 * design.torque / design.l1 and f2 > 0:
            out.append(Contact(k1, k2, th))
    return out


def _explained(f: dict) -> int:
    """Starts where the paper's rule (rest = stable) and physics differ for a named reason."""
    return sum(x["starts"] for x in f["physics_differs"].values())


def _differs_counts(f: dict) -> str:
    c = {r: f["physics_differs"].get(r, {}).get("starts", 0) for r in sm.LEFT_REASONS}
    return f"{c[sm.RIGID_AT_LIMIT]:d}/{c[sm.PULLS_AT_EQUILIBRIUM]:d}"


def _pct(x) -> str:
    return "   n/a" if x is None else f"{100 * x:6.2f}"


def _start(x: dict) -> str:
    why = f" ({x['reason']})" if x.get("reason") else ""
    return (f"k2 = {1e3 * x['k2']:.3g} mm, theta2 = {math.degrees(x['theta2']):.4g} deg: "
            f"analysis {x['analysis']}, simulation {x['simulation']}{why}")


# -- 1. forces and fates on four fingers ---------------------------------------------------------------
def forces_and_fates(args) -> None:
    print(f"== 1. forces (5 contact situations) and fates ({args.fates} starts, seed {args.seed}) per finger ==")
    rng = np.random.default_rng(args.seed)
    diffs, compared, agreeing, explained, t_sim, t_ana = [], 0, 0, 0, 0.0, 0.0
    print(f"{'finger':62s} {'worst rel.':>10s} {'fates':>14s} {'sim s':>7s} {'analysis s':>10s}")
    for name, d in fingers().items():
        cs = situations(d, 5, rng)
        t0 = time.perf_counter()
        sim = sm.build(d, cs)
        rows = [sm.contact_check(sim, c) for c in cs]
        f = sm.fates_check(d, args.fates, args.seed).to_dict()
        t_sim += (ts := time.perf_counter() - t0)
        t0 = time.perf_counter()
        for c in cs:
            d.forces(c.k1, c.k2, c.theta2)
        classify(d, *sm.fate_starts(d, args.fates, args.seed))
        t_ana += (ta := time.perf_counter() - t0)
        worst = max(r.rel_diff for r in rows)
        diffs += [r.rel_diff for r in rows]
        compared, agreeing, explained = (compared + f["compared"], agreeing + f["agreeing"], explained + _explained(f))
        print(f"{name:62s} {worst:10.2g} {f['agreeing']:5d}/{f['compared']:<3d} "
              f"({f['boundary_starts']} edge) {ts:7.1f} {ta:10.3f}")
        for x in f["disagreements"]:
            print(f"    differs: {_start(x)}")
    print(f"\n{len(diffs)} contact situations: worst relative force difference {max(diffs):.2g}, "
          f"median {statistics.median(diffs):.2g} (aim 1e-4)")
    print(f"fates: {agreeing}/{compared} = {100 * agreeing / compared:.2f} % agree away from fate boundaries "
          f"(aim 98 %); {explained} more are the named physics cases (the contact would have to pull where the "
          f"finger rests; with them {100 * (agreeing + explained) / compared:.2f} %)")
    print(f"wall time: simulation {t_sim:.1f} s, analysis of the same situations and starts {t_ana:.3f} s "
          f"(ratio {t_sim / t_ana:.0f})\n")


# -- 2. per-ψ fate sweep -------------------------------------------------------------------------------
REF = {"l1": 55e-3, "l2": 40e-3, "lo": 0.0, "hi": 100 * DEG, "a": 41e-3, "b": 64e-3, "c": 11.5e-3, "Ta": 0.4}
REF_SPRING = Spring(15e-3, -5 * DEG)  # 15 N·mm/rad, neutral -5 deg
B_GRID = np.round(np.arange(5e-3, 150e-3 + 1e-9, 0.5e-3), 6)  # fallback couplers, scanned in order
A_GRID = np.round(np.arange(10e-3, 80e-3 + 1e-9, 1e-3), 6)  # fallback cranks, when no b alone closes the loop


def _fourbar(psi: float, mode: str, spring: Spring, a: float, b: float) -> Design:
    r = REF
    return Design(Finger(r["l1"], r["l2"], r["lo"], r["hi"]), Linkage(a, b, r["c"], psi, mode), spring, r["Ta"])


def sweep_finger(psi: float, mode: str, spring: Spring):
    """(design, note) for the reference four-bar at ψ: reference a, b if they assemble anywhere in
    [0, 100] deg; else the first b of B_GRID (then the first a of A_GRID with it) that does.
    (None, reason) if none does."""
    try:
        return _fourbar(psi, mode, spring, REF["a"], REF["b"]), "reference"
    except CannotAssemble as e:
        why = str(e)
    for a in [REF["a"], *(x for x in A_GRID if x != REF["a"])]:
        for b in B_GRID:
            try:
                d = _fourbar(psi, mode, spring, float(a), float(b))
            except CannotAssemble:
                continue
            return d, f"b = {1e3 * b:g} mm" + ("" if a == REF["a"] else f", a = {1e3 * a:g} mm")
    return None, f"no a in {1e3 * A_GRID[0]:g}..{1e3 * A_GRID[-1]:g} mm, b in {1e3 * B_GRID[0]:g}.." \
                 f"{1e3 * B_GRID[-1]:g} mm assembles ({why})"


def problem_fingers() -> dict:
    """Every problems/*.toml that loads as a finger file (requirements files raise InputError)."""
    out = {}
    for p in sorted((ROOT / "problems").glob("*.toml")):
        try:
            out[p.name] = load_analysis(p).design
        except InputError:
            continue
    return out


COLS = (f"{'arcs [deg]':13s} {'mu*':>6s} {'analysis s/c/o/n':>16s} {'agree':>8s} {'edge':>4s} {'agree %':>7s} "
        f"{'rules %':>7s} {'differs':>7s} {'sim s':>6s} {'ana s':>6s}")
SWEEP_HEAD = f"{'psi':>4s} {'mode':5s} {'spring':6s} {'linkage':9s} " + COLS


def _sweep_row(label: str, d: Design, n: int, seed: int, note: str) -> dict:
    t0 = time.perf_counter()
    f = sm.fates_check(d, n, seed).to_dict()
    ts = time.perf_counter() - t0
    t0 = time.perf_counter()
    classify(d, *sm.fate_starts(d, n, seed))
    ta = time.perf_counter() - t0
    arcs = describe_arcs(d.allowed_arcs()).replace(" deg", "").replace(", ", ",")
    mix = "/".join(str(sum(f["confusion"][k].values())) for k in ("stable", "closing_ejection", "opening_ejection",
                                                                   "never_settles"))
    print(f"{label}{'' if note is None else f' {note:9s}'} {arcs:13s} {mu_star(d).mu_star:6.4f} {mix:>16s} "
          f"{f['agreeing']:4d}/{f['compared']:<3d} {f['boundary_starts']:4d} "
          f"{_pct(f['agreement'])}  {_pct(f['agreement_rules_hold'])}  {_differs_counts(f):>7s} {ts:6.2f} {ta:6.3f}")
    unexplained = [x for x in f["disagreements"] if x["reason"] is None]
    below = f["agreement"] is not None and f["agreement"] < AIM  # every start then, named cases too
    for x in (f["disagreements"] if below else unexplained):
        print(f"      differs: {_start(x)}")
    return {"label": label.strip(), "f": f, "sim_s": ts, "ana_s": ta, "design": d}


def _summary(rows: list[dict], what: str) -> None:
    rows = [r for r in rows if r["f"]["compared"]]
    ag = sum(r["f"]["agreeing"] for r in rows)
    ex = sum(_explained(r["f"]) for r in rows)
    co = sum(r["f"]["compared"] for r in rows)
    per = [r["f"]["agreement_rules_hold"] for r in rows]
    per_raw = [r["f"]["agreement"] for r in rows]
    worst = min(rows, key=lambda r: (r["f"]["agreement_rules_hold"], r["f"]["agreement"]))
    worst_raw = min(rows, key=lambda r: r["f"]["agreement"])
    ts, ta = sum(r["sim_s"] for r in rows), sum(r["ana_s"] for r in rows)
    below = [r["label"] for r in rows if r["f"]["agreement_rules_hold"] < AIM]
    print(f"  {what}: {len(rows)} fingers, {co} starts compared, "
          f"{sum(r['f']['boundary_starts'] for r in rows)} boundary starts set apart")
    print(f"  agreement with the fate map: {ag}/{co} = {100 * ag / co:.2f} % (per finger min "
          f"{100 * min(per_raw):.2f} %, mean {100 * statistics.mean(per_raw):.2f} %; lowest: {worst_raw['label']})")
    print(f"  where the paper's rules hold (named physics cases counted): {ag + ex}/{co} = "
          f"{100 * (ag + ex) / co:.2f} % (per finger min {100 * min(per):.2f} %, "
          f"mean {100 * statistics.mean(per):.2f} %)")
    print(f"  worst finger: {worst['label']}: {worst['f']['agreeing']}/{worst['f']['compared']}, rules hold "
          f"{100 * worst['f']['agreement_rules_hold']:.2f} %")
    named = {c: sum(r["f"]["physics_differs"].get(c, {}).get("starts", 0) for r in rows) for c in sm.LEFT_REASONS}
    print(f"  physics differs: {named[sm.RIGID_AT_LIMIT]} rigid_at_limit, {named[sm.PULLS_AT_EQUILIBRIUM]} "
          f"pulls_at_equilibrium; unexplained disagreements: "
          f"{sum(1 for r in rows for x in r['f']['disagreements'] if x['reason'] is None)}")
    print(f"  fingers below {100 * AIM:g} % where the rules hold: {', '.join(below) if below else 'none'}")
    print(f"  wall time: simulation {ts:.1f} s, analysis of the same starts {ta:.3f} s (ratio {ts / ta:.0f})")


def sweep(args) -> list:
    """Prints the sweep; returns (finger, design, disagreement) for every disagreement no named case explains."""
    n, seed = args.sweep_fates, args.seed
    print(f"== 2. per-psi fate sweep: {n} seeded starts per finger (seed {seed}), fate map at {DEFAULT_RESOLUTION} "
          f"cells ==")
    r = REF
    print(f"reference: l1 = {1e3 * r['l1']:g} mm, l2 = {1e3 * r['l2']:g} mm, theta2 in [0, 100] deg, a = "
          f"{1e3 * r['a']:g} mm, b = {1e3 * r['b']:g} mm, c = {1e3 * r['c']:g} mm, Ta = {r['Ta']:g} N*m; spring "
          f"{1e3 * REF_SPRING.ks:g} N*mm/rad, neutral {REF_SPRING.theta2_0 / DEG:g} deg")
    print("columns: analysis s/c/o/n = the fate map's stable/closing/opening/never-settling among the compared "
          "starts; agree = agreeing/compared away from fate boundaries; edge = boundary starts set apart; agree % = "
          "agreement; rules % = agreement_rules_hold; differs = physics_differs starts rigid_at_limit/"
          "pulls_at_equilibrium; sim s / ana s = wall time of fates_check / of classify on the same starts")
    print(SWEEP_HEAD)
    rows, skipped = [], []
    for psi_deg in args.psi:
        for mode in ("left", "right"):
            for spring_on in (False, True):
                spring = REF_SPRING if spring_on else Spring()
                label = f"{psi_deg:4g} {mode:5s} {'yes' if spring_on else 'no':6s}"
                d, note = sweep_finger(psi_deg * DEG, mode, spring)
                if d is None:
                    skipped.append(f"{label.strip()}: {note}")
                    print(f"{label} skipped: {note}")
                    continue
                rows.append(_sweep_row(label, d, n, seed, note))
    print("skipped: " + ("; ".join(skipped) if skipped else "none (every psi/mode pair assembles with the "
                                                              "reference a, b)"))
    _summary(rows, "four-bar sweep")
    print("\nfinger files in problems/ (every *.toml load_analysis reads; requirements files skipped):")
    print(f"{'file':22s} {'kind':16s} " + COLS)
    prow = []
    for name, d in problem_fingers().items():
        kind = d.transmission.kind + (" + spring" if d.spring.ks > 0 else "")
        prow.append(_sweep_row(f"{name:22s} {kind:16s}", d, n, seed, None) | {"label": name, "kind": kind})
    tendon = [r for r in prow if r["kind"].startswith("tendon")]
    if tendon:
        _summary(tendon, "tendon finger files")
    _summary(prow, "all finger files")
    print()
    return [(r["label"], r["design"], x) for r in rows + prow for x in r["f"]["disagreements"] if x["reason"] is None]


# -- 3. sensitivity to the arbitrary settings -------------------------------------------------------------
VARIANTS = [("nominal", sm.FateSettings(1.0, 1.0)), ("damping x10", sm.FateSettings(damping_ratio=10.0)),
            ("damping x0.1", sm.FateSettings(damping_ratio=0.1)), ("mass x10", sm.FateSettings(mass_scale=10.0)),
            ("mass x0.1", sm.FateSettings(mass_scale=0.1))]


def _min_f1(d: Design, k2: float, theta2: float, theta2_end: float) -> tuple[float, float]:
    """Smallest f1 of eq. (2) (at k1 = l1/2, over Ta/l1) on the contact-held path, the circle |OP| = const, from
    the start to 2 deg beyond theta2_end, and the theta2 [rad] where it is."""
    l1 = d.l1
    dd = l1 * l1 + k2 * k2 + 2 * l1 * k2 * math.cos(theta2)
    lo, hi = d.finger.span()
    beyond = min(max(theta2_end + math.copysign(2 * DEG, theta2_end - theta2), lo), hi)
    th = np.linspace(theta2, beyond, 20001)
    kk = -l1 * np.cos(th) + np.sqrt(np.maximum(dd - (l1 * np.sin(th)) ** 2, 0))
    ok = d.allowed(th) & (kk > 0) & (kk <= d.l2)
    f1, _ = d.forces(0.5 * l1, kk[ok], th[ok])
    i = int(np.argmin(f1))
    return float(f1[i]) / (d.torque / l1), float(th[ok][i])


def sensitivity_fingers() -> dict:
    ref_psi = 156 * DEG
    return {"reproducer (psi 156, right, spring)": _fourbar(ref_psi, "right", REF_SPRING, REF["a"], REF["b"]),
            "fig5_tendon.toml": load_analysis(ROOT / "problems/fig5_tendon.toml").design,
            "linkage_spring.toml": load_analysis(ROOT / "problems/linkage_spring.toml").design}


def _runs(d: Design, settings: sm.FateSettings, k2, th):
    """Per-start fate_run results and the wall time, model build included."""
    t0 = time.perf_counter()
    sim = sm.fate_model(d, settings)
    rows = [sm.fate_run(sim, float(a), float(b)) for a, b in zip(k2, th)]
    return rows, time.perf_counter() - t0, float(sim.model.opt.timestep), sim.t_max


def sensitivity(args, unexplained=()) -> None:
    n, seed = args.sensitivity_starts, args.seed
    print(f"== 3. sensitivity: {n} seeded starts per finger (seed {seed}), each start's simulated fate against the "
          f"nominal run's ==")
    print(f"{'finger':36s} {'settings':13s} {'step us':>7s} {'changed':>7s} {'agree':>8s} {'agree %':>7s} "
          f"{'rules %':>7s} {'dth2 deg':>11s} {'df2 rel':>10s} {'wall s':>7s} {'x nominal':>9s} {'x analysis':>10s} "
          f"{'sim s total':>11s} {'sim s max':>9s} {'never':>5s}")
    total_changed, t_all = 0, {}
    for name, d in sensitivity_fingers().items():
        k2, th = sm.fate_starts(d, n, seed)
        ta = math.inf
        for _ in range(5):
            t0 = time.perf_counter()
            ana = classify(d, k2, th)
            ta = min(ta, time.perf_counter() - t0)
        edge = sm.near_boundary(d, k2, th, DEFAULT_RESOLUTION)
        rest = ~edge
        base = None
        for vname, st in VARIANTS:
            rows, wall, step, t_max = _runs(d, st, k2, th)
            fate = np.array([r[0] for r in rows])
            why = [r[5] for r in rows]
            agree = int((fate[rest] == ana[rest]).sum())
            explained = sum(1 for i in np.flatnonzero(rest & (ana == sm.STABLE) & (fate == sm.LEFT)) if why[i])
            comp = int(rest.sum())
            if base is None:
                base, base_wall = rows, wall
                # the same figures as fates_check's, computed start by start here
                f = sm.fates_check(d, n, seed).to_dict()
                assert (f["agreeing"], f["compared"]) == (agree, comp), (f["agreeing"], f["compared"], agree, comp)
                changed, dth, df = 0, 0.0, 0.0
            else:
                changed = sum(1 for r0, r1 in zip(base, rows) if r0[0] != r1[0])
                same_rest = [(r0, r1) for r0, r1 in zip(base, rows) if r0[0] == r1[0] and r0[0] in (sm.STABLE, sm.LEFT)]
                dth = max((abs(r1[2] - r0[2]) for r0, r1 in same_rest), default=0.0)
                df = max((abs(r1[4] - r0[4]) / max(abs(r0[4]), 1e-3 * d.torque / d.l1) for r0, r1 in same_rest),
                         default=0.0)
            total_changed += changed
            t_sim = sum(r[1] for r in rows)
            t_all.setdefault(vname, []).append((wall / base_wall, wall / ta, t_sim))
            never = int((fate == sm.NEVER).sum())
            print(f"{name:36s} {vname:13s} {1e6 * step:7.1f} {changed:7d} {agree:4d}/{comp:<3d} {_pct(agree / comp)}  "
                  f"{_pct((agree + explained) / comp)}  {dth / DEG:11.2g} {df:10.2g} {wall:7.2f} "
                  f"{wall / base_wall:9.2f} {wall / ta:10.0f} {t_sim:11.1f} {max(r[1] for r in rows):9.2f} {never:5d}")
            if rows is base and agree < AIM * comp:  # below the aim before the named cases: every start that differs
                for i in np.flatnonzero(rest & (fate != ana)):
                    print(f"      differs from the analysis: k2 = {1e3 * k2[i]:.3g} mm, "
                          f"theta2 = {th[i] / DEG:.4g} deg: analysis {sm.FATE_NAMES[int(ana[i])]}, "
                          f"simulation {sm.FATE_NAMES[int(fate[i])]}"
                          + (f" ({why[i]})" if why[i] else ""))
            for i, (r0, r1) in enumerate(zip(base, rows)):
                if r0[0] != r1[0]:
                    print(f"      changed: k2 = {1e3 * k2[i]:.3g} mm, theta2 = {th[i] / DEG:.4g} deg: nominal "
                          f"{sm.FATE_NAMES[r0[0]]}, {vname} {sm.FATE_NAMES[r1[0]]}")
    print(f"  changed fates over all variants and fingers: {total_changed} (claim: 0)")
    for vname, v in t_all.items():
        print(f"  {vname:13s} wall time x nominal {min(x[0] for x in v):.2f}-{max(x[0] for x in v):.2f}, "
              f"x analysis {min(x[1] for x in v):.0f}-{max(x[1] for x in v):.0f}, simulated time "
              f"{sum(x[2] for x in v):.0f} s in all")
    print("  columns: dth2 deg / df2 rel = largest change of the resting theta2 [deg] / relative change of the "
          "resting contact force, over the starts that come to rest in both runs; x nominal = wall time / the "
          "nominal's; x analysis = wall time / the analysis's classify of the same starts (best of 5)")
    if unexplained:
        print(f"\n  the sweep's {len(unexplained)} unexplained disagreements, run with each setting "
              "(fate, simulated time [s], theta2 at the end [deg]; min f1 = smallest eq. (2) f1 at k1 = l1/2, over "
              "Ta/l1, on the contact-held path from the start to 2 deg past where the nominal run ends):")
        moved = 0
        for label, d, x in unexplained:
            cells = []
            for vname, st in VARIANTS:
                r = sm.fate_run(sm.fate_model(d, st), x["k2"], x["theta2"])
                cells.append((vname, r))
            nominal = cells[0][1]
            f1_min, th_min = _min_f1(d, x["k2"], x["theta2"], nominal[2])
            print(f"    {label}: k2 = {1e3 * x['k2']:.3g} mm, theta2 = {x['theta2'] / DEG:.4g} deg, analysis "
                  f"{x['analysis']}; min f1 {f1_min:.2g} at theta2 = {th_min / DEG:.4g} deg")
            for vname, r in cells:
                print(f"      {vname:13s} {sm.FATE_NAMES[r[0]]:17s} {r[1]:7.1f} s  theta2 {r[2] / DEG:8.3f} deg"
                      f"{'' if r[0] == nominal[0] else '  (changed)'}")
            moved += sum(1 for _, r in cells if r[0] != nominal[0])
        print(f"  changed fates on these starts: {moved} of {4 * len(unexplained)} runs")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fates", type=int, help="fate starts per finger in section 1 (default 200; --quick 40)")
    ap.add_argument("--sweep-fates", type=int, help="fate starts per finger in section 2 (default 100; --quick 20)")
    ap.add_argument("--sensitivity-starts", type=int,
                    help="starts per finger in section 3 (default 60; --quick 12)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="fewer starts (above) and psi every 15 deg instead of 5")
    ap.add_argument("--only", action="append", choices=["forces", "sweep", "sensitivity"],
                    help="run only this section (repeatable); default all three")
    args = ap.parse_args()
    for key, full, quick in (("fates", 200, 40), ("sweep_fates", 100, 20), ("sensitivity_starts", 60, 12)):
        if getattr(args, key) is None:
            setattr(args, key, quick if args.quick else full)
    psi_step = 15 if args.quick else 5
    args.psi = list(range(100, 166, psi_step))
    only = set(args.only or ["forces", "sweep", "sensitivity"])
    t0 = time.perf_counter()
    if "forces" in only:
        forces_and_fates(args)
    unexplained = sweep(args) if "sweep" in only else []
    if "sensitivity" in only:
        sensitivity(args, unexplained)
    print(f"total wall time {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
