"""Pareto fronts: our ε-constraint front (`synth pareto`) against pymoo's NSGA-II, same problem.

problems/pareto_tendon.toml, objectives isotropy_error and length. NSGA-II evaluates the same hard
margins and objectives as the NLPs (synth.synthesis.blocks.blocks, vectorised over the population), with a
budget of evaluations stated below; its final non-dominated points are verified like ours. Both
hypervolumes use our front's reference point.

    pip install -e '.[bench]'        # pymoo
    python benchmarks/pareto.py [--points K] [--budgets N,M,...] [--seeds S]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from synth.files.requirements_file import load_requirements
from synth.synthesis.blocks import blocks
from synth.synthesis.pareto import exact_values, front, hypervolume
from synth.synthesis.verify import verify

ROOT = Path(__file__).resolve().parents[1]
NAMES = ["isotropy_error", "length"]


def nsga2(req, budget: int, seed: int, pop: int = 50):
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    lo, hi = req.bounds()
    data = [np.asarray(t.data(), float) for t in req.targets]

    class Finger(Problem):
        def __init__(self):
            n_g = sum(len(m) for m in blocks(req, req.values(0.5 * (lo + hi)), data).hard.values())
            super().__init__(n_var=len(lo), n_obj=2, n_ieq_constr=n_g, xl=lo, xu=hi)

        def _evaluate(self, X, out, *args, **kwargs):
            with np.errstate(all="ignore"):
                v = req.values(X.T)
                b = blocks(req, v, data)
            fs = v["Ta"] / v["l1"]
            iso = np.max(np.abs(np.vstack([np.broadcast_to(e, len(X)) for e in b.isotropy])), axis=0) * fs
            out["F"] = np.c_[iso, np.broadcast_to(v["l1"] + v["l2"], len(X))]
            g = np.vstack([np.broadcast_to(m, len(X)) for ms in b.hard.values() for m in ms])
            out["G"] = np.nan_to_num(-g.T, nan=1e3)

    t = time.perf_counter()
    res = minimize(Finger(), NSGA2(pop_size=pop), ("n_eval", budget), seed=seed, verbose=False)
    wall = time.perf_counter() - t
    X = np.atleast_2d(res.X) if res.X is not None else np.zeros((0, len(lo)))
    pts = [exact_values(req, x) for x in X if verify(req, x).ok]
    F = np.array([[p[n] for n in NAMES] for p in pts]) if pts else np.zeros((0, 2))
    return F, wall, len(X)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=50, help="epsilon values (NSGA-II keeps 50 points)")
    ap.add_argument("--budgets", default="5000,20000,80000", help="NSGA-II evaluation budgets, comma-separated")
    ap.add_argument("--seeds", type=int, default=3, help="NSGA-II seeds per budget (and runs of ours)")
    args = ap.parse_args()
    import casadi  # noqa: F401  imported before the clock, as pymoo is

    req = load_requirements(ROOT / "problems/pareto_tendon.toml")
    walls = []
    for _ in range(args.seeds):  # each run builds its NLPs afresh
        t = time.perf_counter()
        ours = front(req, NAMES, args.points)
        walls.append(time.perf_counter() - t)
    t_ours = max(walls)
    F = np.array([[p.objectives[n] for n in NAMES] for p in ours.points])
    ref = np.array([ours.reference[n] for n in NAMES])
    hv = hypervolume(F, ref)
    print(f"problems/pareto_tendon.toml, objectives {', '.join(NAMES)} (both minimised); reference point "
          f"({ref[0]:.4g} N, {1e3 * ref[1]:.4g} mm)")
    print(f"ours (epsilon-constraint, {args.points} epsilon values): {len(F)} verified points, hypervolume {hv:.6g}, "
          f"{min(walls):.3f}-{t_ours:.3f} s over {len(walls)} runs, {ours.solves} NLP solves, "
          f"{ours.iterations} IPOPT iterations")
    for budget in (int(b) for b in args.budgets.split(",")):
        rows = []
        for seed in range(args.seeds):
            G, wall, n = nsga2(req, budget, seed)
            hv_g = hypervolume(G, ref) if len(G) else 0.0
            tol = 1e-7 * np.ptp(F, axis=0)
            dominated = sum(bool(np.any(np.all(F <= g + tol, axis=1) & np.any(F < g - tol, axis=1))) for g in G)
            rows.append((hv_g, wall))
            print(f"NSGA-II, {budget} evaluations, seed {seed}: {len(G)}/{n} final points verified, hypervolume "
                  f"{hv_g:.6g} ({100 * hv_g / hv:.2f} % of ours), {wall:.2f} s ({wall / t_ours:.1f}x our slowest run); "
                  f"ours dominates {dominated} of them")
        met = all(hv >= h and t_ours <= w / 20 for h, w in rows)
        print(f"  goal at {budget} evaluations (hypervolume >= NSGA-II's in <= 1/20 of its time (issue 21), every seed): "
              f"{'met' if met else 'not met'}; our slowest run takes 1/{min(w for _, w in rows) / t_ours:.1f} "
              "of NSGA-II's fastest")


if __name__ == "__main__":
    main()
