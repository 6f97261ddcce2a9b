"""Reproduce the paper's numbers and figures; write benchmarks/paper/RESULTS.md and PNG figures.

    python benchmarks/paper/reproduce.py [--quick] [--out DIR]

Every row gives the paper's value, ours, their ratio, a check with its tolerance, and the reason
for any difference. --quick uses coarse grids (the test suite runs it that way).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from synth import Design, Finger, Linkage, Tendon
from synth.atlas import Axis, apply, sweep
from synth.criteria.ejection import tendon_closing_ejection_free
from synth.criteria.isotropy import Box, box_forces, isotropic_surface, kappa_stats, sensitivity
from synth.criteria.stability import mu_star
from synth.io import AnalysisInput
from synth.plots import contour_figure, grasp_state_plane_figure, isotropic_surface_figure, save
from synth.solvers.closed_form import tendon_alpha, two_step_distal_length

HERE = Path(__file__).resolve().parent


def row(quantity, paper, ours, check, ok, reason="", fmt="{:.4g}"):
    def s(v):
        return v if isinstance(v, str) else fmt.format(v)

    ratio = ours / paper if isinstance(paper, (int, float)) and isinstance(ours, (int, float)) and paper else None
    return {"quantity": quantity, "paper": s(paper), "ours": s(ours), "ratio": "—" if ratio is None else f"{ratio:.3f}",
            "check": check, "ok": bool(ok), "reason": reason}


def reproduce(quick: bool, out: Path) -> list[dict]:
    rows = []
    n_box = 31 if quick else 101
    res = 40 if quick else 200
    fig5 = Design(Finger(1.0, 2 / 3), Tendon(1.0, 1 / 3))

    # Fig. 5: the isotropic surface
    surf = isotropic_surface(fig5, Box((0.0, 1.0), (1e-3, 2 / 3), (0.0, math.pi / 2), 41 if quick else 121))
    save(isotropic_surface_figure(surf, 1.0, 2 / 3, "Fig. 5: f1 = f2, l2/l1 = 2/3, r2/r1 = 1/3, K = 0"),
         out / "fig5_isotropic_surface.png")
    K2, TH = np.meshgrid(surf.k2, surf.theta2)
    f1, f2 = fig5.forces(surf.k1[surf.on_phalanx], K2[surf.on_phalanx], TH[surf.on_phalanx])
    rows.append(row("Fig. 5: isotropic surface (f1 = f2 on it, max |f1/f2 − 1|)", "figure",
                    float(np.max(np.abs(f1 / f2 - 1))), "≤ 1e-9", np.max(np.abs(f1 / f2 - 1)) <= 1e-9,
                    "drawn in fig5_isotropic_surface.png", "{:.1e}"))

    # Eq. (16) over box (15)
    box = Box.paper(1.0, 2 / 3, n_box)
    ks = kappa_stats(fig5, box, 0.1)
    rows.append(row("Eq. (16): max κ over box (15)", 2.99, ks.max, "|ours − 3| ≤ 1e-9 (closed form)",
                    abs(ks.max - 3) <= 1e-9,
                    "the supremum is the corner k1 = l1/4, k2 = 3l2/4, θ2 = π/2 where f1/f2 = 4; the paper's 2.99 "
                    "is consistent with a grid that stops just short of it, once negative forces are left out"))
    rows.append(row("Eq. (16): min κ over box (15)", 0.0, ks.min, "≤ 0.01", ks.min <= 0.01,
                    "isotropic situations lie in the box"))
    rows.append(row("Eq. (16): mean κ over box (15), where f1, f2 > 0", 0.47, ks.mean, "|ours − 0.55| ≤ 0.02",
                    abs(ks.mean - 0.55) <= 0.02,
                    "no reading of eq. (2) tried gives 0.47 (docs/conventions.md); ours averages κ = |f2 − f1|/f2 over "
                    "a uniform grid of the situations with both forces positive"))
    rows.append(row("Box (15): fraction with a force ≤ 0", "not given", ks.negative_force_fraction,
                    "|ours − 0.506| ≤ 0.01", abs(ks.negative_force_fraction - 0.506) <= 0.01,
                    "f1 < 0 wherever 2 k2 < l1 cos θ2 (α = 1/3)"))
    full = Box((1e-6, 1.0), (1e-6, 2 / 3), (0.0, math.pi / 2), n_box)
    with np.errstate(all="ignore"):
        f1b, f2b = box_forces(fig5, full)
        band_full = float(np.mean(np.abs(f1b / f2b - 1) <= 0.1))
    rows.append(row("10 % band 0.9 f2 ≤ f1 ≤ 1.1 f2: volume fraction of box (15)", 0.003,
                    ks.tolerance_band_fraction, "|ours − 0.046| ≤ 0.005", abs(ks.tolerance_band_fraction - 0.046) <= 0.005,
                    "plotting space assumed = box (15); the paper's 0.3 % does not come out of eq. (2) in any space "
                    f"tried: over 0 ≤ k_i ≤ l_i, 0 ≤ θ2 ≤ π/2 it is {100 * band_full:.2f} %", "{:.4f}"))

    # Eq. (13): sensitivity, and the spring
    k1, k2, th = 0.5, 1 / 3, math.pi / 4
    a = 1 / 3
    s0 = float(sensitivity(k1, k2, -a, 0.0, 1.0))
    eps = 1e-6
    r = [float(np.divide(*Design(Finger(1.0, 2 / 3), Tendon(1.0, x)).forces(k1, k2, th))) for x in (a - eps, a + eps)]
    fd = (r[1] - r[0]) / (2 * eps)
    rows.append(row("Eq. (13): ∂(f1/f2)/∂α at k1 = l1/2, k2 = l2/2, θ2 = 45°, K = 0", -k2 / (k1 * a * a), s0,
                    "|ours/finite difference − 1| ≤ 1e-6", abs(s0 / fd - 1) <= 1e-6, "paper's formula, checked by "
                    "finite differences of eq. (2)"))
    K = 0.1  # paper's K > 0: T2 = K θ2 Ta aids flexion
    sK = float(sensitivity(k1, k2, -a, K * th, 1.0))
    ks_phys = 0.1
    sS = float(sensitivity(k1, k2, -a, -ks_phys * th, 1.0))
    rows.append(row("Eq. (13) with the paper's spring K = 0.1 (T2 = Kθ2Ta)", -k2 / (k1 * (a + K * th) ** 2), sK,
                    "|ours| < |K = 0|", abs(sK) < abs(s0),
                    f"the spring reduces the sensitivity for K > 0 as the paper says; a return spring that resists "
                    f"flexion (ks = {ks_phys} Ta/rad, T2 = −ks θ2, the physical sign) raises it to {sS:.3g}"))

    # Fig. 6: the grasp-state plane of the Fig. 5 finger
    save(grasp_state_plane_figure(fig5, 80 if quick else 160, title="Fig. 6: l2/l1 = 2/3, r2/r1 = 1/3"),
         out / "fig6_grasp_state_plane.png")
    m6 = mu_star(fig5, res)
    rows.append(row("Fig. 6: μ* of the Fig. 5 finger, full range", "not given", m6.mu_star,
                    "parts sum to 1", abs(sum(m6.parts.values()) - 1) < 1e-12,
                    f"closing {m6.closing_ejection:.3f}, opening {m6.opening_ejection:.3f}: drawn in "
                    "fig6_grasp_state_plane.png"))

    # Soft Gripper
    sg = {a: mu_star(Design(Finger(1.0, 1.0), Tendon(1.0, a)), res).mu_star for a in (1 / 3, 0.55)}
    rows.append(row("Soft Gripper (l1 = l2, r2/r1 = 1/3), full range: μ*", 0.28, sg[1 / 3], "|ours − 0.28| ≤ 0.01",
                    abs(sg[1 / 3] - 0.28) <= 0.01, "1/3 read as the integer (3:1) pulley law (docs/conventions.md)"))
    rows.append(row("Same lengths, r2/r1 = 0.55: μ*", 0.45, sg[0.55], "|ours − 0.45| ≤ 0.01",
                    abs(sg[0.55] - 0.45) <= 0.01))
    gain = sg[0.55] / sg[1 / 3] - 1
    rows.append(row("Gain from 1/3 to 0.55", 0.60, gain, "|ours − 0.60| ≤ 0.05", abs(gain - 0.6) <= 0.05,
                    "the paper rounds 0.45/0.28"))
    lim = {a: mu_star(Design(Finger(1.0, 1.0, 0.0, math.pi / 2), Tendon(1.0, a)), res) for a in (1 / 3, 0.55)}
    rows.append(row("Soft Gripper, 0 ≤ θ2 ≤ π/2: μ*", 1.0, lim[1 / 3].mu_star, "= 1", lim[1 / 3].mu_star == 1.0))
    rows.append(row("r2/r1 = 0.55, 0 ≤ θ2 ≤ π/2: μ*", 1.0, lim[0.55].mu_star, "closing part > 0",
                    lim[0.55].closing_ejection > 0,
                    "a thin closing-ejection sliver stays near k2 = l2 because e(0) = 0.55/0.45 l1 > l2 "
                    "(docs/conventions.md); the paper's 'perfect 1' holds for 1/3 only"))

    # Fig. 7: μ* over (r2/r1, l2/l1), tendon, full range
    nx, ny = (16, 12) if quick else (91, 86)
    inp = AnalysisInput(Design(Finger(1.0, 1.0), Tendon(1.0, 1 / 3)), [], Box.paper(1.0, 1.0), 0.1, res // 2)
    ax7 = [Axis("r2/r1", np.linspace(0.05, 0.95, nx)), Axis("l2/l1", np.linspace(0.3, 2.0, ny))]
    t = time.perf_counter()
    Z7 = sweep(inp, ax7, "mu_star", resolution=40 if quick else 100)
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
        rows.append(row(f"Fig. 7, l2/l1 = 1: the two r2/r1 reaching μ* = {target}", "two ratios",
                        f"{lo_a:.3f} and {hi_a:.3f}", "higher one has closing-ejection, lower one none", ok,
                        f"closing part {m_lo.closing_ejection:.3f} at {lo_a:.3f} (opening {m_lo.opening_ejection:.3f}),"
                        f" {m_hi.closing_ejection:.3f} at {hi_a:.3f}; {nx}×{ny} grid in {t7:.1f} s"))
    # Fig. 8: linkage, b = l1, ψ = π/2; axes a/l1 and c/l1 (l2 = l1)
    lk = AnalysisInput(Design(Finger(1.0, 1.0), Linkage(0.6, 1.0, 0.3, math.pi / 2, "right")), [],
                       Box.paper(1.0, 1.0), 0.1, res // 2)
    nx8, ny8 = (12, 10) if quick else (61, 56)
    ax8 = [Axis("a/l1", np.linspace(0.1, 1.5, nx8)), Axis("c/l1", np.linspace(0.05, 1.0, ny8))]
    Z8 = sweep(lk, ax8, "mu_star", resolution=40 if quick else 100)
    # the paper's Fig. 8 is for the full θ2 range: keep the linkages that close over the whole circle
    full_circle = np.array([[apply(apply(lk.design, "a/l1", x), "c/l1", y).allowed_arcs() is None
                             for x in ax8[0].values] for y in ax8[1].values])
    Z8 = np.where(full_circle, Z8, np.nan)
    save(contour_figure(ax8[0].values, ax8[1].values, Z8, "a/l1", "c/l1",
                        "Fig. 8: μ*, linkage, b = l1, ψ = π/2, l2 = l1, mode right (blank: no full turn)"),
         out / "fig8_mu_star_linkage.png")
    i8 = np.unravel_index(np.nanargmax(Z8), Z8.shape)
    rows.append(row("Fig. 8: max μ* of the linkage family (b = l1, ψ = π/2, l2 = l1)", "figure",
                    float(Z8[i8]), "0 < max ≤ 1", 0 < Z8[i8] <= 1,
                    f"axes chosen: a/l1 and c/l1 (the two remaining normalised lengths, l2 = l1); max at a/l1 = "
                    f"{ax8[0].values[i8[1]]:.2f}, c/l1 = {ax8[1].values[i8[0]]:.2f}; "
                    f"{int(np.isnan(Z8).sum())} of {Z8.size} points cannot close over the full circle (left blank)"))

    # the two-step rule
    l1 = 0.06
    a2 = tendon_alpha(0.03, 0.02, math.radians(45), l1)
    l2min = two_step_distal_length(a2, l1)
    good = mu_star(Design(Finger(l1, 1.05 * l2min, 0.0, math.pi / 2), Tendon(0.009, 0.009 * a2)), res)
    bad = mu_star(Design(Finger(l1, 0.9 * l2min, 0.0, math.pi / 2), Tendon(0.009, 0.009 * a2)), res)
    rows.append(row("Two-step rule: α by eq. (6) at (30 mm, 20 mm, 45°), l1 = 60 mm; then l2 > αl1/(1−α)",
                    "no closing-ejection", f"α = {a2:.4f}, l2 > {1e3 * l2min:.2f} mm",
                    "l2 = 1.05×bound: closing part 0; 0.9×bound: > 0",
                    good.closing_ejection == 0 and bad.closing_ejection > 0
                    and tendon_closing_ejection_free(l1, 1.05 * l2min, a2),
                    f"μ* = {good.mu_star:.3f} at 1.05× (0 ≤ θ2 ≤ π/2) and {bad.mu_star:.3f} at 0.9× "
                    f"(closing part {bad.closing_ejection:.3f})"))
    return rows


def write(rows, path: Path, quick: bool, wall: float) -> None:
    L = ["# Reproduction of Birglen & Gosselin, *Optimal Design of 2-Phalanx Underactuated Fingers*", "",
         f"Generated by `python benchmarks/paper/reproduce.py{' --quick' if quick else ''}` in {wall:.0f} s. "
         "Figures: `fig5_isotropic_surface.png`, `fig6_grasp_state_plane.png`, `fig7_mu_star_tendon.png`, "
         "`fig8_mu_star_linkage.png` beside this file (generated, not committed).", "",
         "| quantity | paper | ours | ratio | check | passes | why they differ |", "| --- | --- | --- | --- | --- | --- | --- |"]
    def cell(x):
        return str(x).replace("|", "\\|")

    for r in rows:
        L.append("| " + " | ".join(cell(r[k]) for k in ("quantity", "paper", "ours", "ratio", "check")) +
                 f" | {'yes' if r['ok'] else 'NO'} | {cell(r['reason'])} |")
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
    sys.exit(0 if all(r["ok"] for r in rows) else 1)


if __name__ == "__main__":
    main()
