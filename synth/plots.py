"""Figures: the finger with its forces, the grasp-state plane (paper Fig. 6), forces against θ2,
contour maps (Figs. 7–8) and the isotropic surface (Fig. 5). Matplotlib, Agg backend."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from .criteria.stability import CLOSING, NEVER, OPENING, STABLE, grasp_state_plane  # noqa: E402
from .finger import contact_point  # noqa: E402
from .statics import proximal_moment  # noqa: E402
from .transmissions.linkage import closure  # noqa: E402

FATE_COLOURS = ["white", "#cfe8cf", "#f4a582", "#92c5de", "#bbbbbb"]  # outside, stable, closing, opening, never


def grasp_state_plane_figure(design, resolution: int = 120, trajectories: int = 7, title: str | None = None):
    """Regions by fate, the equilibrium curve, and a few contact trajectories (level sets of d) with arrows."""
    p = grasp_state_plane(design, resolution)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    th, k2 = np.degrees(p.theta2), p.k2 / design.l2
    ax.pcolormesh(th, k2, p.fate.T, cmap=ListedColormap(FATE_COLOURS), vmin=-0.5, vmax=4.5, shading="nearest")
    ax.plot(np.degrees(p.equilibrium_theta2), p.equilibrium_k2 / design.l2, ".", ms=1.5, color="navy",
            label="equilibrium curve f1 = 0")
    TH, K2 = np.meshgrid(p.theta2, p.k2, indexing="ij")
    px, py = contact_point(K2, TH, design.l1)
    d = np.hypot(px, py)
    levels = np.linspace(d[p.fate != 0].min(), d[p.fate != 0].max(), trajectories + 2)[1:-1]
    ax.contour(th, k2, d.T, levels=levels, colors="k", linestyles="dotted", linewidths=0.8)
    # arrows: the direction of motion on each trajectory, (θ̇2, k̇2) ∝ −f1 (k2 + l1 cos θ2, l1 k2 sin θ2)
    sel = (slice(None, None, max(1, len(p.theta2) // 18)), slice(None, None, max(1, len(p.k2) // 9)))
    t, k = TH[sel], K2[sel]
    ok = p.fate[sel] != 0
    R, T2 = design.R(t[:, 0])[:, None], design.T2(t[:, 0])[:, None]
    s = -np.sign(proximal_moment(k, t, design.l1, R, T2, design.torque))
    u, v = s * (k + design.l1 * np.cos(t)), s * design.l1 * k * np.sin(t)
    # convert to plot units (deg, k2/l2) and normalise
    u, v = np.degrees(u) / 360, v / design.l2
    n = np.hypot(u, v) + 1e-300
    ax.quiver(np.degrees(t)[ok], (k / design.l2)[ok], (u / n)[ok], (v / n)[ok], angles="uv", pivot="mid",
              scale=40, width=0.003, color="k")
    from matplotlib.patches import Patch

    handles = [Patch(color=FATE_COLOURS[c], label=n) for c, n in ((STABLE, "stable"), (CLOSING, "closing-ejection"),
                                                                   (OPENING, "opening-ejection"), (NEVER, "never settles"))]
    ax.legend(handles=handles + ax.get_legend_handles_labels()[0], loc="upper right", fontsize=7)
    ax.set_xlabel("θ2 [deg]")
    ax.set_ylabel("k2 / l2")
    ax.set_ylim(0, 1)
    ax.set_title(title or "grasp-state plane")
    return fig


def finger_figure(design, k1: float, k2: float, theta2: float, scale: float | None = None):
    """The finger in its proximal frame at one contact situation, forces as arrows to scale."""
    l1, l2 = design.l1, design.l2
    f1, f2 = (float(f) for f in design.forces(k1, k2, theta2))
    fig, ax = plt.subplots(figsize=(5, 5))
    O, O1 = np.zeros(2), np.array([l1, 0.0])
    e2 = np.array([math.cos(theta2), math.sin(theta2)])
    tip = O1 + l2 * e2
    ax.plot(*np.c_[O, O1], "-", lw=6, color="#555", solid_capstyle="round")
    ax.plot(*np.c_[O1, tip], "-", lw=6, color="#888", solid_capstyle="round")
    ax.plot(*np.c_[O, O1], "o", color="k")
    t = design.transmission
    if t.kind == "linkage":
        cl = closure(theta2, l1, t.a, t.b, t.c, t.psi, t.sigma)
        ax.plot([0, cl.Ax, cl.Bx, l1], [0, cl.Ay, cl.By, 0], "-o", color="tab:purple", lw=1.5, ms=3,
                label="crank a, coupler b, output c")
    big = max(abs(f1), abs(f2), 1e-12)
    scale = scale or 0.4 * l1 / big
    pts = [O, O1, tip]
    for P, n, f, name in ((np.array([k1, 0.0]), np.array([0.0, 1.0]), f1, "f1"),
                          (O1 + k2 * e2, np.array([-e2[1], e2[0]]), f2, "f2")):
        # the force on the object points along the phalanx normal (flexion side) when positive
        ax.annotate("", xy=P + scale * f * n, xytext=P,
                    arrowprops=dict(arrowstyle="->", color="tab:red" if f >= 0 else "tab:blue", lw=2))
        ax.text(*(P + scale * f * n), f" {name} = {f:.3g} N", fontsize=8)
        pts.append(P + scale * f * n)
    if t.kind == "linkage":
        pts += [np.array([cl.Ax, cl.Ay]), np.array([cl.Bx, cl.By])]
    lo, hi = np.min(pts, axis=0), np.max(pts, axis=0)
    pad = 0.08 * max(hi - lo)
    ax.set_xlim(lo[0] - pad, hi[0] + 3 * pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_title(f"k1 = {k1 * 1e3:.3g} mm, k2 = {k2 * 1e3:.3g} mm, θ2 = {math.degrees(theta2):.3g}°  "
                 f"(arrows {1e3 * scale:.3g} mm/N)", fontsize=8)
    ax.set_xlabel("x [m] (proximal frame)")
    ax.set_ylabel("y [m]")
    if t.kind == "linkage":
        ax.legend(fontsize=7)
    return fig


def forces_figure(design, k1: float, k2: float, n: int = 361):
    """f1 and f2 against θ2 at fixed contact positions, over where the finger can be."""
    from .criteria.ejection import theta2_samples

    th = theta2_samples(design, n)
    f1, f2 = design.forces(k1, k2, th)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(np.degrees(th), f1, label="f1 (proximal)")
    ax.plot(np.degrees(th), np.broadcast_to(f2, th.shape), label="f2 (distal)")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("θ2 [deg]")
    ax.set_ylabel("force [N]")
    ax.set_title(f"k1 = {k1 * 1e3:.3g} mm, k2 = {k2 * 1e3:.3g} mm")
    ax.legend()
    return fig


def contour_figure(x, y, Z, xlabel, ylabel, title, mark=None, levels=None, extra=None):
    """A filled contour map of Z[i, j] over (x[j], y[i]); ``mark`` = (x, y) of the current design."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    cs = ax.contourf(x, y, Z, levels=levels or 20, cmap="viridis")
    fig.colorbar(cs, ax=ax)
    ax.contour(x, y, Z, levels=cs.levels[::2], colors="k", linewidths=0.4)
    if extra:
        extra(ax)
    if mark is not None:
        ax.plot(*mark, "r*", ms=12, label="current design")
        ax.legend(fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    return fig


def isotropic_surface_figure(surface, l1: float, l2: float, title: str):
    """The isotropic surface f1 = f2 in (k1, k2, θ2) (paper Fig. 5)."""
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    K2, TH = np.meshgrid(surface.k2 / l2, np.degrees(surface.theta2))
    K1 = np.where(surface.on_phalanx, surface.k1 / l1, np.nan)
    ax.plot_surface(K1, K2, TH, cmap="viridis", edgecolor="none")
    ax.set_xlabel("k1 / l1")
    ax.set_ylabel("k2 / l2")
    ax.set_zlabel("θ2 [deg]")
    ax.set_title(title)
    return fig


def save(fig, path: str | Path) -> Path:
    from .files.output import atomic

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        return atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, bbox_inches="tight", format=path.suffix[1:]))
    finally:
        plt.close(fig)


def analysis_plots(inp, out_dir: str | Path) -> list[Path]:
    """`synth analyze --plot DIR`: the finger at each contact, its grasp-state plane, f1 and f2 vs θ2."""
    d = inp.design
    out = [save(finger_figure(d, c.k1, c.k2, c.theta2), Path(out_dir) / f"finger_contact_{i}.png")
           for i, c in enumerate(inp.contacts)]
    out.append(save(grasp_state_plane_figure(d), Path(out_dir) / "grasp_state_plane.png"))
    k1, k2 = (inp.contacts[0].k1, inp.contacts[0].k2) if inp.contacts else (d.l1 / 2, d.l2 / 2)
    out.append(save(forces_figure(d, k1, k2), Path(out_dir) / "forces_vs_theta2.png"))
    return out
