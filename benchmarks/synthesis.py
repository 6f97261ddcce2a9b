"""Synthesis speed: 1000 linkage IOP solves (a = b, ψ = π/2, c fixed) reusing one built NLP.

Compares, on the same problems (problems/design_linkage_iop.toml with the target varied):
  - CasADi/IPOPT, the NLP built once and re-solved with the target as a parameter;
  - scipy.optimize.minimize(method="SLSQP") on the same constraints with exact Jacobians from
    CasADi (what a competent engineer would write instead), and, for reference, SLSQP on the numpy
    margins with finite differences;
  - the closed form (eq. 9, corrected), which both must reproduce to 1e-8.
Only targets whose closed-form design meets every margin of the NLP are used.

    python benchmarks/synthesis.py [--n 1000]
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from synth.files.requirements_file import load_requirements
from synth.synthesis.blocks import blocks
from synth.synthesis.solvers.closed_form import linkage_a_equals_b
from synth.synthesis.solvers.nlp import ipopt

ROOT = Path(__file__).resolve().parents[1]


def targets(req, nlp, n, rng):
    """n random targets whose closed-form solution exists and meets every margin of the NLP."""
    v = req.values(np.array([0.05]))
    out = []
    while len(out) < n:
        k1, k2, th = rng.uniform(0.2, 0.95) * v["l1"], rng.uniform(0.2, 0.95) * v["l2"], rng.uniform(0.05, 1.5)
        a, mode = linkage_a_equals_b(k1, k2, th, v["l1"], v["c"], v["ks"], v["theta2_0"], v["Ta"])
        if mode != req.assembly_mode:
            continue
        lo, hi = req.bounds()
        if lo[0] <= a <= hi[0] and max(nlp.violations([a], data=[k1, k2, th]).values()) <= 1e-9:
            out.append(((k1, k2, th), a))
    return out


def slsqp(req, data, x0):
    """The same problem for scipy: isotropy = 0, every other margin ≥ 0, x̂ in [0, 1]."""
    lo, hi = req.bounds()
    span = hi - lo

    def margins(z):
        b = blocks(req, req.values(lo + span * z), [data])
        return np.array(b.isotropy_exact, float), np.array([m for ms in b.hard.values() for m in ms], float)

    cons = [{"type": "eq", "fun": lambda z: margins(z)[0]}, {"type": "ineq", "fun": lambda z: margins(z)[1]}]
    t = time.perf_counter()
    r = minimize(lambda z: 1e-3 * float(np.sum((z - x0) ** 2)), x0, method="SLSQP", bounds=[(0, 1)] * len(lo),
                 constraints=cons, options={"ftol": 1e-14, "maxiter": 200})
    return lo + span * r.x, r.success, time.perf_counter() - t


def slsqp_exact(nlp, data, x0):
    """SLSQP on the NLP's own constraints g(z, p), with their exact Jacobian from CasADi."""
    p = np.r_[data, x0, nlp.param_values]
    eq = np.flatnonzero(nlp.lbg == nlp.ubg)
    ineq = np.flatnonzero(nlp.lbg != nlp.ubg)  # all lbg = 0 ≤ g here

    def g(z):
        return np.array(nlp.g_fun(z, p)).ravel()

    def jac(z):
        return np.array(nlp.g_jac(z, p))

    cons = [{"type": "eq", "fun": lambda z: g(z)[eq], "jac": lambda z: jac(z)[eq]},
            {"type": "ineq", "fun": lambda z: g(z)[ineq], "jac": lambda z: jac(z)[ineq]}]
    t = time.perf_counter()
    r = minimize(lambda z: 1e-3 * float(np.sum((z - x0) ** 2)), x0, jac=lambda z: 2e-3 * (z - x0),
                 method="SLSQP", bounds=[(0, 1)] * nlp.n, constraints=cons, options={"ftol": 1e-14, "maxiter": 200})
    return nlp.lo + nlp.span * r.x, r.success, time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    args = ap.parse_args()
    req = load_requirements(ROOT / "problems/design_linkage_iop.toml")
    t = time.perf_counter()
    solver = ipopt(req)  # the NLP built once, IPOPT on it
    nlp = solver.problem
    build = time.perf_counter() - t
    probs = targets(req, nlp, args.n, np.random.default_rng(0))
    x0 = nlp.starts(1)[0]
    ip_t, ip_ok, ip_err, sq_t, sq_ok, sq_err, ex_t, ex_ok = [], 0, [], [], 0, [], [], 0
    for (data, a) in probs:
        t = time.perf_counter()
        r = solver.solve(data=data, x0s=[x0])
        ip_t.append(time.perf_counter() - t)
        e = abs(r.x[0] - a) / a
        ip_err.append(e)
        ip_ok += bool(r.success and e <= 1e-8)
        xs, ok, dt = slsqp_exact(nlp, np.array(data), x0)
        ex_t.append(dt)
        ex_ok += bool(ok and abs(xs[0] - a) / a <= 1e-8)
        xs, ok, dt = slsqp(req, np.array(data), x0)
        sq_t.append(dt)
        e = abs(xs[0] - a) / a
        sq_err.append(e)
        sq_ok += bool(ok and e <= 1e-8)
    n = len(probs)
    med_ip, med_sq, med_ex = statistics.median(ip_t), statistics.median(sq_t), statistics.median(ex_t)
    print(f"{n} linkage IOP problems (a = b, psi = pi/2, c fixed; target varied), one start each")
    print(f"NLP build once: {1e3 * build:.1f} ms ({len(nlp.lbg)} constraints, theta2 grid {req.grid})")
    print(f"{'':22s} {'median ms':>10s} {'p90 ms':>8s} {'mean ms':>8s} {'converged to eq. (9) within 1e-8':>34s}")
    print(f"{'CasADi/IPOPT':22s} {1e3 * med_ip:10.2f} {1e3 * np.percentile(ip_t, 90):8.2f} {1e3 * np.mean(ip_t):8.2f} "
          f"{ip_ok:>20d}/{n} ({100 * ip_ok / n:.1f}%)")
    print(f"{'SLSQP, CasADi Jacobians':22s} {1e3 * med_ex:10.2f} {1e3 * np.percentile(ex_t, 90):8.2f} {1e3 * np.mean(ex_t):8.2f} "
          f"{ex_ok:>20d}/{n} ({100 * ex_ok / n:.1f}%)")
    print(f"{'scipy SLSQP (FD)':22s} {1e3 * med_sq:10.2f} {1e3 * np.percentile(sq_t, 90):8.2f} {1e3 * np.mean(sq_t):8.2f} "
          f"{sq_ok:>20d}/{n} ({100 * sq_ok / n:.1f}%)")
    print(f"speed ratio (median, one core each): SLSQP with exact Jacobians / IPOPT {med_ex / med_ip:.2f}x, "
          f"SLSQP with finite differences / IPOPT {med_sq / med_ip:.1f}x;  IPOPT median {1e3 * med_ip:.2f} ms "
          f"(target <= 5 ms)")
    print(f"closed form vs NLP: max relative difference in a over converged solves "
          f"{max(e for e in ip_err if e <= 1e-8):.2e}; median {statistics.median(ip_err):.2e}")


if __name__ == "__main__":
    main()
