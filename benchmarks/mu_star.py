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

    python benchmarks/mu_star.py [--resolution N] [--step H] [--repeat N] [--converged N]
"""
from __future__ import annotations

import argparse
import math
import statistics
import time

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
    ratio_where_closed,
)
from synth.model.finger import TWO_PI
from synth.model.statics import proximal_moment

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=60, help="k2 cells of the grid both methods classify")
    ap.add_argument("--step", type=float, default=2e-3, help="RK4 step, × l1 of travel of P")
    ap.add_argument("--repeat", type=int, default=30, help="timed runs of the event method")
    ap.add_argument("--ivp", type=int, default=100, help="starts per design for the solve_ivp baseline")
    ap.add_argument("--converged", type=int, default=1600, help="grid cells of the converged reference")
    ap.add_argument("--matched", type=int, default=240, help="grid cells of the RK4 baseline run for accuracy")
    args = ap.parse_args()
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


if __name__ == "__main__":
    main()
