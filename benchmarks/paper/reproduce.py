"""Reproduce the paper's numbers and figures; write benchmarks/paper/RESULTS.md and PNG figures.

    python benchmarks/paper/reproduce.py [--quick] [--out DIR]

Every row gives the paper's value, ours, their ratio and a status set against the paper's printed
value: *reproduced* (within the stated tolerance of it), *differs* (with the reason), or *not
comparable* (the paper prints a figure or nothing). A separate self-check, where a row has one,
tests our number against an independent computation (a closed form, finite differences, RK4),
never against a number of ours. --quick uses coarse grids (the test suite runs it that way).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from synth import Design, Finger, Linkage, Tendon
from synth.analysis.analysis import stability
from synth.analysis.ejection import tendon_closing_ejection_free
from synth.analysis.isotropy import Box, box_forces, isotropic_surface, kappa_stats, sensitivity
from synth.analysis.stability import integrate_fate, mu_star
from synth.files.finger_file import FingerFile
from synth.plots.figures import contour_figure, grasp_state_plane_figure, isotropic_surface_figure, save
from synth.synthesis.atlas import Axis, apply, sweep
from synth.synthesis.solvers.closed_form import tendon_alpha, two_step_distal_length

HERE = Path(__file__).resolve().parent


STATUSES = ("reproduced", "differs", "not comparable")


def row(quantity, paper, ours, tol=None, holds=None, reason="", check="—", check_ok=True, fmt="{:.4g}"):
    """One result. Numeric `paper` with `tol`: reproduced iff |ours − paper| ≤ tol. A qualitative claim
    of the paper: `holds` says whether ours shows it. Otherwise not comparable."""
    def s(v):
        return v if isinstance(v, str) else fmt.format(v)

    numeric = isinstance(paper, (int, float)) and isinstance(ours, (int, float))
    if numeric and tol is not None:
        status, against = ("reproduced" if abs(ours - paper) <= tol else "differs"), f"±{tol:g}"
    elif holds is not None:
        status, against = ("reproduced" if holds else "differs"), "the claim"
    else:
        status, against = "not comparable", "—"
    ratio = ours / paper if numeric and paper else None
    return {"quantity": quantity, "paper": s(paper), "ours": s(ours), "ratio": "—" if ratio is None else f"{ratio:.3f}",
            "status": status, "tolerance": against, "check": check, "ok": bool(check_ok), "reason": reason}


def reproduce(quick: bool, out: Path) -> list[dict]:
    n_box = 31 if quick else 101
    res = 40 if quick else 200
    fig5 = Design(Finger(1.0, 2 / 3), Tendon(1.0, 1 / 3))
    rows = _isotropy_rows(fig5, n_box, quick, out) + _sensitivity_rows() + _mu_star_rows(fig5, res, quick, out)
    return rows + _fig7_rows(res, quick, out) + _fig8_rows(res, quick, out) + _two_step_rows(res) + _soft_gripper_rows()


SOFT_N = 10  # phalanges of the n-phalanx Soft Gripper rows: the seed gives no number (assumed, as Hirose's SG-I)


def _soft_gripper_rows() -> list[dict]:
    """Section 2's claims on Hirose's n-phalanx Soft Gripper, with the model of n phalanges.

    Assumed where the seed gives no numbers: n = 10 equal phalanges, no springs; the exact law r_i ∝ N_i²
    (N_i = n − i + 1, phalanges from joint i to the tip), the integer approximation N² − N + 1 (3:1 at n = 2,
    the reading that reproduces μ* = 0.28)."""
    from scipy.optimize import least_squares

    from synth import Design, Finger, Tendon
    from synth.analysis.isotropy import isotropic_radii, isotropy_error
    from synth.model.statics import contact_jacobian

    n, l = SOFT_N, 1.0
    chain = Finger(lengths=(l,) * n)
    N = np.arange(n, 0, -1, dtype=float)
    straight, mid = np.zeros(n), np.full(n, l / 2)
    radii = np.array(isotropic_radii(chain, mid, straight, 1.0))
    quad = float(np.abs(radii - N ** 2 / n ** 2).max())
    exact = Design(chain, Tendon(radii=tuple(N ** 2)))
    f = exact.contact_forces(mid, straight)
    # a second computation of the same forces: the moment of each sub-chain about its joint, by hand (θ = 0:
    # the moment arm of f_j about joint i is (j − i + 1/2) l)
    arms = np.array([[(j - i + 0.5) * l if j >= i else 0.0 for j in range(n)] for i in range(n)])
    f_hand = np.linalg.solve(arms, N ** 2 / N[0] ** 2)
    rows = [row(f"Soft Gripper, n = {n} (assumed): the isotropic pulley radii at eq. (1) (θ_i = 0, k_i = l_i/2) vary "
                "quadratically", "quadratic", f"r_i/r_1 = (N_i/n)², max deviation {quad:.1e}", holds=quad < 1e-12,
                check="forces of r ∝ N² by J⁻ᵀTᵀt against the moment arms (j − i + 1/2) l solved by hand",
                check_ok=bool(np.allclose(f, f_hand * f[0] / f_hand[0], rtol=1e-12)
                              and np.ptp(f) < 1e-12 * f[0]),
                reason="closed form joint by joint (synth.analysis.isotropy.isotropic_radii): τ_i = f Σ_{j≥i} J_ji = "
                       "f l N_i²/2")]
    # isotropic only at eq. (1): among straight fingers with one k on every phalanx, only k = l/2; in general not
    ks = np.linspace(0.05, 0.95, 91)
    errs = np.array([float(isotropy_error(exact.contact_forces(np.full(n, k), straight))) for k in ks])
    only = bool(np.all((errs < 1e-9 * f[0]) == np.isclose(ks, 0.5)))

    def residual(z):  # another isotropic situation: every f_i equal, θ_i > 0 free, k_i free
        k, th = z[:n], np.r_[0.0, z[n:]]
        g = exact.contact_forces(k, th)
        return g[1:] - g[0]

    z0 = np.r_[np.full(n, 0.45), np.full(n - 1, 0.15)]
    sol = least_squares(residual, z0, bounds=(np.r_[np.full(n, 0.05), np.zeros(n - 1)],
                                              np.r_[np.full(n, 0.95), np.full(n - 1, 1.2)]),
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    g = exact.contact_forces(sol.x[:n], np.r_[0.0, sol.x[n:]])
    other = bool(np.ptp(g) < 1e-9 * abs(g[0]) and g[0] > 0 and np.abs(sol.x[n:]).max() > 0.05)
    rows_J = contact_jacobian(list(sol.x[:n]), list(np.r_[0.0, sol.x[n:]]), chain.lengths)
    J = np.array([[rows_J[i][j] if j <= i else 0.0 for j in range(n)] for i in range(n)])
    rows.append(row("Same: isotropic only at eq. (1)", "one and only one configuration",
                    f"the only straight one with equal k_i: {'yes' if only else 'no'}; another, bent: "
                    f"{'found' if other else 'none found'}", holds=only and not other,
                    check="the bent situation's forces re-solved from J (cond. " f"{np.linalg.cond(J):.0f})",
                    check_ok=bool(not other or np.ptp(np.linalg.solve(J.T, Design(
                        chain, Tendon(radii=tuple(N ** 2))).joint_torques(np.r_[0.0, sol.x[n:]]))) < 1e-9 * abs(g[0])),
                    reason=f"among straight fingers with one k on all {n} phalanges only k = l/2 is isotropic; but "
                           f"f = J⁻ᵀTᵀt gives n − 1 = {n - 1} equations in 2n − 1 = {2 * n - 1} unknowns, and a bent "
                           f"isotropic situation exists (max θ_i = {np.degrees(sol.x[n:]).max():.1f}°, "
                           f"f_i = {g[0]:.4g} Ta/l): the claim holds for the straight finger only"))
    approx = Design(chain, Tendon(radii=tuple(N ** 2 - N + 1)))
    fa = approx.contact_forces(mid, straight)
    fa = fa / fa[-1]
    alt = bool(np.allclose(fa[-1::-2], [1] + [2] * (len(fa[-1::-2]) - 1), atol=1e-12)
               and np.allclose(fa[-2::-2], 0, atol=1e-12))
    rows.append(row("Same, with the integer approximation of the radii: equal forces on one phalanx in two",
                    "one in two", "forces from the tip: " + ", ".join(f"{x:.3g}" for x in fa[::-1][:6]) + ", …",
                    holds=alt, reason="assumed approximation N² − N + 1 (3:1 at n = 2, as the 2-phalanx row above); "
                    "every second phalanx below the tip gets no force, the others twice the tip's: 2.0 throughout, "
                    "equal to each other but not to the tip's"))
    area_under = float(np.sum(N ** 2))
    area_between = float(np.sum(np.abs(N ** 2 - (N ** 2 - N + 1))))
    rows.append(row("Fig. 4: area under the exact and approximated curves over the area between them",
                    "more than 20 to 1", f"{area_under / area_between:.1f} to 1 (n = {n})",
                    holds=area_under / area_between > 20,
                    reason="Fig. 4 is not in the seed's text; read as pulley radius against joint, exact N² against "
                           "N² − N + 1: the ratio is (n + 1)(2n + 1)/(3(n − 1)), over 20 only from n = 28"))
    return rows


def _isotropy_rows(fig5, n_box, quick, out) -> list[dict]:
    rows = []
    # Fig. 5: the isotropic surface
    surf = isotropic_surface(fig5, Box((0.0, 1.0), (1e-3, 2 / 3), (0.0, math.pi / 2), 41 if quick else 121))
    save(isotropic_surface_figure(surf, 1.0, 2 / 3, "Fig. 5: f1 = f2, l2/l1 = 2/3, r2/r1 = 1/3, K = 0"),
         out / "fig5_isotropic_surface.png")
    K2, TH = np.meshgrid(surf.k2, surf.theta2)
    f1, f2 = fig5.forces(surf.k1[surf.on_phalanx], K2[surf.on_phalanx], TH[surf.on_phalanx])
    err = float(np.max(np.abs(f1 / f2 - 1)))
    rows.append(row("Fig. 5: isotropic surface (max |f1/f2 − 1| on it)", "figure", err,
                    reason="drawn in fig5_isotropic_surface.png", check="f1 = f2 by eq. (2): ≤ 1e-9",
                    check_ok=err <= 1e-9, fmt="{:.1e}"))

    # Eq. (16) over box (15)
    box = Box.paper(1.0, 2 / 3, n_box)
    ks = kappa_stats(fig5, box, 0.1)
    rows.append(row("Eq. (16): max κ over box (15)", 2.99, ks.max, 0.005, check="closed form 3 (f1/f2 = 4): ≤ 1e-9",
                    check_ok=abs(ks.max - 3) <= 1e-9, reason="the supremum is the corner k1 = l1/4, k2 = 3l2/4, θ2 = π/2 where f1/f2 = 4; the paper's 2.99 "
                    "is consistent with a grid that stops just short of it, once negative forces are left out"))
    rows.append(row("Eq. (16): min κ over box (15)", 0.0, ks.min, 0.005, reason="isotropic situations lie in the box"))
    rows.append(row("Eq. (16): mean κ over box (15), where f1, f2 > 0", 0.47, ks.mean, 0.005,
                    reason="no reading of eq. (2) tried gives 0.47 (docs/conventions.md); ours averages κ = |f2 − f1|/f2 over "
                    "a uniform grid of the situations with both forces positive"))
    k1g, k2g, thg = np.meshgrid(*box.axes(), indexing="ij")
    # f1 ≤ 0 iff k2 (1 − α) ≤ α l1 cos θ2, α = 1/3; points on the boundary (up to round-off) may go either way
    lo, hi = (float(np.mean(2 * k2g - np.cos(thg) <= e)) for e in (-1e-9, 1e-9))
    rows.append(row("Box (15): fraction with a force ≤ 0", "not given", ks.negative_force_fraction,
                    reason="f1 ≤ 0 wherever 2 k2 ≤ l1 cos θ2 (α = 1/3)", check="that inequality on the grid",
                    check_ok=lo <= ks.negative_force_fraction <= hi))
    full = Box((1e-6, 1.0), (1e-6, 2 / 3), (0.0, math.pi / 2), n_box)
    with np.errstate(all="ignore"):
        f = box_forces(fig5, full)[0]
        f1b, f2b = f[..., 0], f[..., 1]
        band_full = float(np.mean(np.abs(f1b / f2b - 1) <= 0.1))
    rows.append(row("10 % band 0.9 f2 ≤ f1 ≤ 1.1 f2: volume fraction of box (15)", 0.003,
                    ks.tolerance_band_fraction, 0.0005, reason="plotting space assumed = box (15); the paper's 0.3 % does not come out of eq. (2) in any space "
                    f"tried: over 0 ≤ k_i ≤ l_i, 0 ≤ θ2 ≤ π/2 it is {100 * band_full:.2f} %", fmt="{:.4f}"))
    return rows


def _sensitivity_rows() -> list[dict]:
    rows = []
    k1, k2, th = 0.5, 1 / 3, math.pi / 4
    a = 1 / 3
    s0 = float(sensitivity(k1, k2, -a, 0.0, 1.0))
    eps = 1e-6
    r = [float(np.divide(*Design(Finger(1.0, 2 / 3), Tendon(1.0, x)).forces(k1, k2, th))) for x in (a - eps, a + eps)]
    fd = (r[1] - r[0]) / (2 * eps)
    rows.append(row("Eq. (13): ∂(f1/f2)/∂α at k1 = l1/2, k2 = l2/2, θ2 = 45°, K = 0", -6.0, s0, 0.005,
                    reason="", check="finite differences of eq. (2): ≤ 1e-6 relative", check_ok=abs(s0 / fd - 1) <= 1e-6))
    K = 0.1  # paper's K > 0: T2 = K θ2 Ta aids flexion
    sK = float(sensitivity(k1, k2, -a, K * th, 1.0))
    ks_phys = 0.1
    sS = float(sensitivity(k1, k2, -a, -ks_phys * th, 1.0))
    rows.append(row("Eq. (13) with the paper's spring K = 0.1 (T2 = Kθ2Ta): the spring reduces the sensitivity",
                    "reduces it", f"{sK:.3g} vs {s0:.3g}", holds=abs(sK) < abs(s0),
                    reason=f"the spring reduces the sensitivity for K > 0 as the paper says; a return spring that resists "
                    f"flexion (ks = {ks_phys} Ta/rad, T2 = −ks θ2, the physical sign) raises it to {sS:.3g}"))
    return rows


def _mu_star_rows(fig5, res, quick, out) -> list[dict]:
    rows = []
    save(grasp_state_plane_figure(stability(fig5, 80 if quick else 160)[0], title="Fig. 6: l2/l1 = 2/3, r2/r1 = 1/3"),
         out / "fig6_grasp_state_plane.png")
    m6 = mu_star(fig5, res)
    p = m6.plane
    rng = np.random.default_rng(0)
    cells = np.argwhere(p.fate != 0)[rng.choice(int((p.fate != 0).sum()), 20 if quick else 60, replace=False)]
    agree = np.mean([integrate_fate(fig5, p.k2[j], p.theta2[i]) == p.fate[i, j] for i, j in cells])
    rows.append(row("Fig. 6: μ* of the Fig. 5 finger, full range", "not given", m6.mu_star,
                    reason=f"closing {m6.closing_ejection:.3f}, opening {m6.opening_ejection:.3f}: drawn in "
                    "fig6_grasp_state_plane.png", check=f"RK4 fates of {len(cells)} starts: {100 * agree:.0f} % agree",
                    check_ok=agree >= 0.95))

    # Soft Gripper
    sg = {a: mu_star(Design(Finger(1.0, 1.0), Tendon(1.0, a)), res).mu_star for a in (1 / 3, 0.55)}
    rows.append(row("Soft Gripper (l1 = l2, r2/r1 = 1/3), full range: μ*", 0.28, sg[1 / 3], 0.01,
                    reason="1/3 read as the integer (3:1) pulley law (docs/conventions.md); the paper prints two digits"))
    rows.append(row("Same lengths, r2/r1 = 0.55: μ*", 0.45, sg[0.55], 0.01, reason="the paper prints two digits"))
    gain = sg[0.55] / sg[1 / 3] - 1
    rows.append(row("Gain from 1/3 to 0.55", 0.60, gain, 0.05, reason="the paper rounds 0.45/0.28"))
    lim = {a: mu_star(Design(Finger(1.0, 1.0, 0.0, math.pi / 2), Tendon(1.0, a)), res) for a in (1 / 3, 0.55)}
    rows.append(row("Soft Gripper, 0 ≤ θ2 ≤ π/2: μ*", 1.0, lim[1 / 3].mu_star, 0.0))
    rows.append(row("r2/r1 = 0.55, 0 ≤ θ2 ≤ π/2: μ*", 1.0, lim[0.55].mu_star, 0.0,
                    reason="a thin closing-ejection sliver stays near k2 = l2 because e(0) = 0.55/0.45 l1 > l2 "
                    "(docs/conventions.md); the paper's 'perfect 1' holds for 1/3 only"))
    return rows


def _fig7_rows(res, quick, out) -> list[dict]:
    rows = []
    nx, ny = (16, 12) if quick else (91, 86)
    inp = FingerFile(Design(Finger(1.0, 1.0), Tendon(1.0, 1 / 3)), [], Box.paper(1.0, 1.0), 0.1, res // 2)
    ax7 = [Axis("r2/r1", np.linspace(0.05, 0.95, nx)), Axis("l2/l1", np.linspace(0.3, 2.0, ny))]
    t = time.perf_counter()
    Z7 = sweep(inp, ax7, "mu_star", resolution=40 if quick else None)
    t7 = time.perf_counter() - t
    target = 0.40
    j1 = int(np.argmin(np.abs(ax7[1].values - 1.0)))
    line = Z7[j1]
    above = np.where(line >= target)[0]

    def extra(ax):
        al = np.linspace(0.05, 0.95, 200)
        ax.plot(al, al / (1 - al), "w--", label="l2 = α l1/(1 − α)")
        ax.contour(ax7[0].values, ax7[1].values, Z7, levels=[target], colors="r", linewidths=1.5)
        if above.size:
            for i in (above[0], above[-1]):
                ax.plot(ax7[0].values[i], ax7[1].values[j1], "ro")
        ax.set_ylim(0.3, 2.0)
        ax.legend(loc="lower right", fontsize=7)

    save(contour_figure(ax7[0].values, ax7[1].values, Z7, "r2/r1", "l2/l1",
                        f"Fig. 7: μ*, tendon, full θ2 range (red: μ* = {target})", extra=extra),
         out / "fig7_mu_star_tendon.png")
    if above.size:
        lo_a, hi_a = ax7[0].values[above[0]], ax7[0].values[above[-1]]
        m_lo = mu_star(Design(Finger(1.0, 1.0), Tendon(1.0, lo_a)), res)
        m_hi = mu_star(Design(Finger(1.0, 1.0), Tendon(1.0, hi_a)), res)
        ok = m_lo.closing_ejection == 0 and m_hi.closing_ejection > 0
        rows.append(row(f"Fig. 7, l2/l1 = 1: two r2/r1 reach μ* = {target}; the higher one suffers closing-ejection",
                        "two ratios", f"{lo_a:.3f} and {hi_a:.3f}", holds=ok, reason=f"closing part {m_lo.closing_ejection:.3f} at {lo_a:.3f} (opening {m_lo.opening_ejection:.3f}),"
                        f" {m_hi.closing_ejection:.3f} at {hi_a:.3f}; {nx}×{ny} grid in {t7:.1f} s"))
    return rows


def _fig8_rows(res, quick, out) -> list[dict]:
    # linkage, b = l1, ψ = π/2; axes a/l1 and c/l1 (l2 = l1)
    lk = FingerFile(Design(Finger(1.0, 1.0), Linkage(0.6, 1.0, 0.3, math.pi / 2, "right")), [],
                       Box.paper(1.0, 1.0), 0.1, res // 2)
    nx8, ny8 = (12, 10) if quick else (61, 56)
    ax8 = [Axis("a/l1", np.linspace(0.1, 1.5, nx8)), Axis("c/l1", np.linspace(0.05, 1.0, ny8))]
    Z8 = sweep(lk, ax8, "mu_star", resolution=40 if quick else None)
    # the paper's Fig. 8 is for the full θ2 range: keep the linkages that close over the whole circle
    full_circle = np.array([[apply(apply(lk.design, "a/l1", x), "c/l1", y).allowed_arcs() is None
                             for x in ax8[0].values] for y in ax8[1].values])
    Z8 = np.where(full_circle, Z8, np.nan)
    save(contour_figure(ax8[0].values, ax8[1].values, Z8, "a/l1", "c/l1",
                        "Fig. 8: μ*, linkage, b = l1, ψ = π/2, l2 = l1, mode right (blank: no full turn)"),
         out / "fig8_mu_star_linkage.png")
    i8 = np.unravel_index(np.nanargmax(Z8), Z8.shape)
    return [row("Fig. 8: max μ* of the linkage family (b = l1, ψ = π/2, l2 = l1)", "figure", float(Z8[i8]),
                reason=f"axes chosen: a/l1 and c/l1 (the two remaining normalised lengths, l2 = l1); max at a/l1 = "
                    f"{ax8[0].values[i8[1]]:.2f}, c/l1 = {ax8[1].values[i8[0]]:.2f}; "
                    f"{int(np.isnan(Z8).sum())} of {Z8.size} points cannot close over the full circle (left blank)")]


def _two_step_rows(res) -> list[dict]:
    l1 = 0.06
    a2 = tendon_alpha(0.03, 0.02, math.radians(45), l1)
    l2min = two_step_distal_length(a2, l1)
    good = mu_star(Design(Finger(l1, 1.05 * l2min, 0.0, math.pi / 2), Tendon(0.009, 0.009 * a2)), res)
    bad = mu_star(Design(Finger(l1, 0.9 * l2min, 0.0, math.pi / 2), Tendon(0.009, 0.009 * a2)), res)
    return [row("Two-step rule: α by eq. (6) at (30 mm, 20 mm, 45°), l1 = 60 mm; then l2 > αl1/(1−α) is free of "
                "closing-ejection", "no closing-ejection", f"α = {a2:.4f}, l2 > {1e3 * l2min:.2f} mm",
                holds=good.closing_ejection == 0 and bad.closing_ejection > 0
                and tendon_closing_ejection_free(l1, 1.05 * l2min, a2),
                reason=f"μ* = {good.mu_star:.3f} at 1.05× (0 ≤ θ2 ≤ π/2) and {bad.mu_star:.3f} at 0.9× "
                    f"(closing part {bad.closing_ejection:.3f})")]


def write(rows, path: Path, quick: bool, wall: float) -> None:
    L = ["# Reproduction of Birglen & Gosselin, *Optimal Design of 2-Phalanx Underactuated Fingers*", "",
         f"Generated by `python benchmarks/paper/reproduce.py{' --quick' if quick else ''}` in {wall:.0f} s. "
         "Figures: `fig5_isotropic_surface.png`, `fig6_grasp_state_plane.png`, `fig7_mu_star_tendon.png`, "
         "`fig8_mu_star_linkage.png` beside this file (generated, not committed).", "",
         "Status is set against the paper's printed value; the self-check compares ours with an independent "
         "computation.", "",
         "| quantity | paper | ours | ratio | status (tolerance) | self-check | why they differ |",
         "| --- | --- | --- | --- | --- | --- | --- |"]
    def cell(x):
        return str(x).replace("|", "\\|")

    for r in rows:
        check = r["check"] + ("" if r["check"] == "—" else (": passes" if r["ok"] else ": FAILS"))
        L.append("| " + " | ".join(cell(r[k]) for k in ("quantity", "paper", "ours", "ratio")) +
                 f" | {r['status']} ({r['tolerance']}) | {cell(check)} | {cell(r['reason'])} |")
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    L += ["", ", ".join(f"{n} {s}" for s, n in counts.items()) + "."]
    path.write_text("\n".join(L) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="coarse grids")
    ap.add_argument("--out", type=Path, default=HERE)
    args = ap.parse_args()
    t = time.perf_counter()
    rows = reproduce(args.quick, args.out)
    write(rows, args.out / "RESULTS.md", args.quick, time.perf_counter() - t)
    print((args.out / "RESULTS.md").read_text())
    sys.exit(0 if all(r["ok"] for r in rows) else 1)  # a failed self-check; "differs" is an answer


if __name__ == "__main__":
    main()
