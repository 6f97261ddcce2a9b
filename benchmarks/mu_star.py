"""μ* speed: the event method of synth.analysis.stability against a vectorised RK4 integrator.

The baseline is what a competent engineer would write instead: every start of the same midpoint
grid integrated together with numpy (RK4, unit speed of P, fixed step), each stopped at its first
event (f1 changes sign, a joint limit or linkage stop, k2 = l2, or a full turn). It runs in full,
not extrapolated, at a resolution it finishes in well under a minute. Both methods classify the same
grid, so their fates are compared start by start.

Then μ* itself: the quadrature over the circles |OP| = d (`mu_star_circles`, what every command reports) and the
grid at its default resolution, both against the grid at 1600 cells, a second method converged to ~1e-5, and
against the RK4 baseline's μ* (the stable share of its grid above, timed there): the ratio is RK4's time over the
circles'. The baseline's μ* is the less accurate by far (its grid's error), so the ratio understates the gain.

Last, the circles against the code of commit --today (issue 33 item 4 started from 463bf33), loaded from git into
this process beside the current one and timed interleaved with it: its time per design and the ratio, and the
largest difference in any share (stable, closing, opening, never) over --agree random designs of every kind.
--today-only prints that part alone (with the RK4 baseline at --resolution cells for its ratio).

    python benchmarks/mu_star.py [--resolution N] [--step H] [--repeat N] [--converged N] [--today-only]
"""
from __future__ import annotations

import argparse
import math
import pathlib
import statistics
import subprocess
import sys
import time
import types

import numpy as np

from synth import Design, Finger, Linkage, Spring, Tendon
from synth.analysis.stability import (
    CLOSING,
    NEVER,
    OPENING,
    OUTSIDE,
    STABLE,
    grasp_state_plane,
    integrate_fates,
    mu_star,
    mu_star_circles,
    mu_star_shares,
    ratio_where_closed,
)
from synth.model.errors import SynthError
from synth.model.finger import TWO_PI
from synth.model.statics import proximal_moment

ROOT = pathlib.Path(__file__).resolve().parents[1]

DESIGNS = {
    "tendon, full range (Fig. 6)": Design(Finger(0.06, 0.04), Tendon(0.009, 0.003)),
    "tendon + spring, limits": Design(Finger(0.05, 0.035, math.radians(-20), math.radians(110)),
                                      Tendon(0.01, 0.004), Spring(0.02, 0.2), 0.1),
    "linkage, full range": Design(Finger(0.05, 0.035), Linkage(0.03, 0.05, 0.01, math.radians(120), "right")),
    "linkage + spring, limits": Design(Finger(0.05, 0.035, 0.0, math.radians(100)),
                                       Linkage(0.03, 0.05, 0.01, math.radians(120), "right"),
                                       Spring(0.02, math.radians(-5)), 0.2),
}


def ivp_fate(d: Design, k2: float, th: float) -> int:
    """Fate of one start by scipy's solve_ivp (RK45, rtol 1e-8) with terminal events, as an engineer
    might write it with an ODE library: same rate and events as rk4_fates, on the circle's length."""
    from scipy.integrate import solve_ivp

    l1, l2, Ta = d.l1, d.l2, d.torque
    arcs = d.allowed_arcs()

    def f1(t, k):
        tt = np.array([t])
        return float(proximal_moment(k, t, l1, ratio_where_closed(d, tt)[0], d.T2(tt)[0], Ta))

    s0 = math.copysign(1.0, f1(th, k2))

    def rhs(_, y):
        t, k = y
        dd = math.sqrt(l1 * l1 + k * k + 2 * l1 * k * math.cos(t))
        return [-s0 * (k + l1 * math.cos(t)) / (k * dd), -s0 * l1 * math.sin(t) / dd]

    def tip(_, y):
        return y[1] - l2
    tip.terminal = True

    def equilibrium(_, y):
        return f1(y[0], y[1]) * s0
    equilibrium.terminal, equilibrium.direction = True, -1
    events = [tip, equilibrium]
    for lo, hi in arcs or []:
        for edge in (lo, hi):
            ev = (lambda e: lambda _, y: y[0] - e)(edge)
            ev.terminal = True
            events.append(ev)
    d0 = math.sqrt(l1 * l1 + k2 * k2 + 2 * l1 * k2 * math.cos(th))
    sol = solve_ivp(rhs, (0.0, TWO_PI * d0), [th, k2], events=events, rtol=1e-8, atol=1e-12 * l1)
    hit = [i for i, e in enumerate(sol.t_events) if len(e)]
    if not hit:
        return NEVER
    if hit[0] == 0:
        return CLOSING if sol.y[0, -1] > sol.y[0, -2] else OPENING
    return STABLE


def load_stability(commit: str):
    """synth.analysis.stability as of ``commit`` (git show), as a module of its own on the current model."""
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{commit}:synth/analysis/stability.py"],
                         capture_output=True, text=True, check=True).stdout
    name = f"synth.analysis._stability_{commit}"
    mod = types.ModuleType(name)
    mod.__package__ = "synth.analysis"
    sys.modules[name] = mod
    exec(compile(src, f"synth/analysis/stability.py@{commit}", "exec"), mod.__dict__)
    return mod


def random_designs(seed: int, n: int) -> list:
    """n random designs of every kind μ* takes: tendons (full circle or limits), tendons with a spring and limits,
    four-bars (full circle where they assemble everywhere, or limits), four-bars with a spring and limits."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        lim = rng.random() < 0.5
        lo = rng.uniform(-1.0, 0.8)
        f = Finger(1.0, rng.uniform(0.4, 1.5), *((lo, lo + rng.uniform(0.5, 2.5)) if lim else ()))
        try:
            tr = Tendon(1.0, rng.uniform(0.05, 1.6)) if rng.random() < 0.5 else Linkage(
                rng.uniform(0.3, 0.9), rng.uniform(0.5, 1.2), rng.uniform(0.1, 0.3), math.radians(rng.uniform(90, 170)),
                "right")
            sp = Spring(rng.uniform(0, 0.3), rng.uniform(-0.5, 0.5)) if lim and rng.random() < 0.6 else Spring()
            out.append(Design(f, tr, sp, 1.0))
        except SynthError:
            pass
    return out


def versus_today(args, rk4) -> None:
    """The circles now against the code of --today, in this process: time per design, ratio, agreement."""
    old = load_stability(args.today)
    print(f"\nmu* by the circles now and by the code of {args.today} (same process, interleaved; median and fastest "
          f"of {args.repeat}); RK4 s: the {args.resolution}-cell baseline, RK4/now on the medians")
    print(f"{'design':30s} {'now ms':>13s} {f'{args.today} ms':>13s} {'ratio':>11s} {'|diff|':>8s} {'RK4 s':>6s} "
          f"{'RK4/now':>8s}")
    for name, d in DESIGNS.items():
        mu_star_circles(d), old.mu_star_circles(d)  # warm-up
        tn, to = [], []
        for _ in range(args.repeat):
            t = time.perf_counter()
            c = mu_star_circles(d)
            tn.append(time.perf_counter() - t)
            t = time.perf_counter()
            c_old = old.mu_star_circles(d)
            to.append(time.perf_counter() - t)
        now, then = statistics.median(tn), statistics.median(to)
        print(f"{name:30s} {1e3 * now:6.3f} {1e3 * min(tn):6.3f} {1e3 * then:6.3f} {1e3 * min(to):6.3f} "
              f"{then / now:5.2f} {min(to) / min(tn):5.2f} {abs(c - c_old):8.1e} {rk4[name][0]:6.2f} "
              f"{rk4[name][0] / now:8.0f}")
    designs = random_designs(1, args.agree)
    worst, where = 0.0, None
    for d in designs:
        diff = np.abs(np.array(list(mu_star_shares(d).parts.values()))
                      - np.array(list(old.mu_star_shares(d).parts.values()))).max()
        if diff > worst:
            worst, where = diff, d
    kinds = {k: sum(1 for d in designs if k(d)) for k in (
        lambda d: d.transmission.kind == "tendon" and d.spring.ks == 0,
        lambda d: d.transmission.kind == "tendon" and d.spring.ks > 0,
        lambda d: d.transmission.kind == "linkage" and d.allowed_arcs() is None,
        lambda d: d.transmission.kind == "linkage" and d.allowed_arcs() is not None)}
    print(f"{len(designs)} random designs (tendons {list(kinds.values())[0]}, tendons with a spring "
          f"{list(kinds.values())[1]}, four-bars on the full circle {list(kinds.values())[2]}, on arcs "
          f"{list(kinds.values())[3]}): largest difference in any share from {args.today}: {worst:.1e}"
          + (f" ({where})" if worst > 1e-9 else ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=60, help="k2 cells of the grid both methods classify")
    ap.add_argument("--step", type=float, default=2e-3, help="RK4 step, × l1 of travel of P")
    ap.add_argument("--repeat", type=int, default=30, help="timed runs of the event method")
    ap.add_argument("--ivp", type=int, default=100, help="starts per design for the solve_ivp baseline")
    ap.add_argument("--converged", type=int, default=1600, help="grid cells of the converged reference")
    ap.add_argument("--matched", type=int, default=240, help="grid cells of the RK4 baseline run for accuracy")
    ap.add_argument("--today", default="463bf33", help="git commit whose mu_star_circles is timed beside today's")
    ap.add_argument("--agree", type=int, default=400, help="random designs compared with --today's code")
    ap.add_argument("--today-only", action="store_true", help="only the comparison with --today (and RK4's time)")
    args = ap.parse_args()
    if args.today_only:
        rk4 = {}
        for name, d in DESIGNS.items():
            p = grasp_state_plane(d, args.resolution)
            cells = np.argwhere(p.fate != OUTSIDE)
            t = time.perf_counter()
            integrate_fates(d, p.k2[cells[:, 1]], p.theta2[cells[:, 0]], args.step)
            rk4[name] = (time.perf_counter() - t, None)
        versus_today(args, rk4)
        return
    print(f"grid: {args.resolution} k2 cells; RK4 step {args.step} l1, all starts together, run in full\n")
    print(f"{'design':30s} {'starts':>7s} {'mu*':>7s} {'event ms':>9s} {'RK4 s':>7s} {'ratio':>7s} {'agree':>7s}"
          f" {'mu* RK4':>8s} {'ivp ms/start':>12s} {'ivp agree':>9s}")
    rng = np.random.default_rng(0)
    rk4 = {}
    for name, d in DESIGNS.items():
        grasp_state_plane(d, args.resolution)  # warm-up
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            p = grasp_state_plane(d, args.resolution)
            times.append(time.perf_counter() - t)
        fast = statistics.median(times)
        cells = np.argwhere(p.fate != OUTSIDE)
        k2, th = p.k2[cells[:, 1]], p.theta2[cells[:, 0]]
        t = time.perf_counter()
        base = integrate_fates(d, k2, th, args.step)
        slow = time.perf_counter() - t
        ours = p.fate[cells[:, 0], cells[:, 1]]
        rk4[name] = (slow, float(np.mean(base == STABLE)))
        mu = float(np.mean(ours == STABLE))
        pick = rng.choice(len(cells), size=min(args.ivp, len(cells)), replace=False)
        t = time.perf_counter()
        ivp = np.array([ivp_fate(d, float(k2[i]), float(th[i])) for i in pick])
        per = (time.perf_counter() - t) / len(pick)
        print(f"{name:30s} {len(cells):7d} {mu:7.4f} {fast * 1e3:9.2f} {slow:7.2f} {slow / fast:7.0f} "
              f"{100 * np.mean(base == ours):6.2f}% {np.mean(base == STABLE):8.4f} {per * 1e3:12.2f} "
              f"{100 * np.mean(ivp == ours[pick]):8.1f}%")
    print(f"\nmu* itself: the circle quadrature (6 nodes) and the grid at its default 100 cells, against the "
          f"grid at {args.converged} cells (converged to ~1e-5)")
    print(f"{'design':30s} {'circles ms':>10s} {'|err|':>9s} {'grid ms':>8s} {'|err|':>9s} {'reference':>10s} "
          f"{'RK4 s':>6s} {'|err|':>8s} {'RK4/circles':>11s}")
    base60 = {}
    for name, d in DESIGNS.items():
        ref = mu_star(d, args.converged).mu_star
        tc, tg = [], []
        for _ in range(args.repeat):
            t = time.perf_counter()
            c = mu_star_circles(d)
            tc.append(time.perf_counter() - t)
            t = time.perf_counter()
            g = mu_star(d).mu_star
            tg.append(time.perf_counter() - t)
        t_rk4, mu_rk4 = rk4[name]
        base60[name] = (t_rk4, mu_rk4)
        print(f"{name:30s} {1e3 * statistics.median(tc):10.3f} {abs(c - ref):9.1e} {1e3 * statistics.median(tg):8.2f} "
              f"{abs(g - ref):9.1e} {ref:10.5f} {t_rk4:6.2f} {abs(mu_rk4 - ref):8.1e} "
              f"{t_rk4 / statistics.median(tc):11.0f}")
        rk4[name] = (statistics.median(tc), ref)
    print(f"\nthe RK4 baseline on a {args.matched}-cell grid (every start, run in full), nearer the circles' accuracy")
    print(f"{'design':30s} {'starts':>8s} {'RK4 s':>7s} {'|err|':>8s} {'RK4/circles':>11s}")
    for name, d in DESIGNS.items():
        p = grasp_state_plane(d, args.matched)
        cells = np.argwhere(p.fate != OUTSIDE)
        t = time.perf_counter()
        base = integrate_fates(d, p.k2[cells[:, 1]], p.theta2[cells[:, 0]], args.step)
        slow = time.perf_counter() - t
        tc, ref = rk4[name]
        print(f"{name:30s} {len(cells):8d} {slow:7.2f} {abs(np.mean(base == STABLE) - ref):8.1e} {slow / tc:11.0f}")
    versus_today(args, base60)


if __name__ == "__main__":
    main()
