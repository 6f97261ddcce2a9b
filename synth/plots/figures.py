"""Figures: the finger with its objects and forces, forces against θ2, the grasp-state plane (paper
Fig. 6), contour maps (Figs. 7–8), the isotropic surface (Fig. 5) and the design-review report.
Matplotlib, Agg backend; lengths in mm and angles in deg on every axis.

Every element a reader looks for carries a label (legend entry) and an SVG id (``gid``), e.g.
``object_0``, ``palm``, ``pulley_proximal``, ``tendon``, ``joint_limits``, ``f1_contact_0``; the
tests look for them.
"""
from __future__ import annotations

import functools
import math
import threading
import unicodedata
from pathlib import Path

import matplotlib
import matplotlib.lines
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Arc, Circle, Patch
from matplotlib.ticker import MaxNLocator

from ..analysis.analysis import held_phalanges
from ..analysis.ejection import theta2_samples
from ..analysis.stability import CLOSING, NEVER, OPENING, STABLE
from ..exports.report import box_ranges
from ..exports.sketch import finger_sketch, force_colour, part_id, spring_text
from ..files.output import atomic
from ..model.errors import InputError
from ..model.finger import Contact, contact_point
from ..model.parameters import lookup
from ..model.statics import proximal_moment
from ..model.units import DISPLAY

# The figures' style, applied inside each figure function (matplotlib.rc_context): importing this module
# changes neither matplotlib's backend nor its global rcParams, and figures are plain Figure objects
# (no pyplot state), so a notebook or a script keeps its own settings.
STYLE = {"font.size": 10, "axes.titlesize": 10, "axes.labelsize": 10, "legend.fontsize": 8.5,
         "xtick.labelsize": 9, "ytick.labelsize": 9, "svg.fonttype": "none"}


# Matplotlib is not thread-safe: rc_context changes the global rcParams, and text is measured and drawn with font
# objects every figure shares. Every figure function of this module (and save) holds FIGURE_LOCK while it runs, so
# figures made from several threads of one process are drawn one at a time and come out as if made alone.
FIGURE_LOCK = threading.RLock()


def styled(fn):
    """Run a figure function under STYLE, holding FIGURE_LOCK."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with FIGURE_LOCK, matplotlib.rc_context(STYLE):
            return fn(*args, **kwargs)
    return wrapper


def plain(text) -> str:
    """A title as matplotlib should draw it, literally: ``$`` escaped (no mathtext: a file named ``$\\frac{$.toml``
    is drawn as named), control characters and lone surrogates as U+FFFD."""
    return "".join("\ufffd" if unicodedata.category(c) in ("Cc", "Cs") else c for c in str(text)).replace("$", r"\$")

MM = 1e3
FATE_COLOURS = ["white", "#cfe8cf", "#f4a582", "#92c5de", "#bbbbbb"]  # outside, stable, closing, opening, never
FATE_LABELS = {STABLE: "stable", CLOSING: "closing-ejection", OPENING: "opening-ejection", NEVER: "never settles"}
CONTACT_COLOURS = ["tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown"]
# metric → (name on the figure, unit, kind or None); kinds are shown in their display units
METRIC_LABELS = {"mu_star": ("μ*", ""), "closing_ejection_free": ("free of closing-ejection", ""),
                 "kappa_max": ("max κ over the box", ""), "kappa_min": ("min κ over the box", ""),
                 "kappa_mean": ("mean κ over the box", ""),
                 "negative_force_fraction": ("fraction of the box with a force ≤ 0", ""),
                 "isotropy_error": ("f1 − f2", "N"), "f1": ("f1", "N"), "f2": ("f2", "N"),
                 "closing_margin": ("least closing torque", "N·m"), "drive_margin": ("least joint torque per unit Ta over the range", "")}


def _outside_legend(ax, **kw):
    """A legend to the right of the axes, clear of the data."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, frameon=False, **kw)


def draw_finger(ax, design, contact=None, theta1: float = 0.0, obj=None, palm: float | None = None,
                label_forces: bool = True, label_springs: bool = True):
    """The finger in the base frame [mm] at one contact situation (θ2 = 0 without one), rotated by θ1.

    Draws the `synth.exports.sketch.finger_sketch` of it: the phalanges, the transmission (pulley pitch
    circles and the tendon, or the four-bar), the joint limits as an arc at O1, the object ``obj`` (a cylinder)
    and the palm line y = ``palm``, each torsion spring as a coil at its joint (``label_springs``: with its ks beside
    it), and the contact forces as arrows to scale (red: pushing on the object, blue: pulling)."""
    sk = finger_sketch(design, contact, theta1, obj, palm)
    O, O1, tip = (np.array(p) for p in (sk.O, sk.O1, sk.tip))
    ax.plot(*np.c_[O, O1], "-", lw=7, color="#555", solid_capstyle="round", gid="proximal_phalanx",
            label="proximal phalanx (l1)", zorder=3)
    ax.plot(*np.c_[O1, tip], "-", lw=7, color="#999", solid_capstyle="round", gid="distal_phalanx",
            label="distal phalanx (l2)", zorder=3)
    ax.plot(*np.c_[O, O1], "o", color="k", ms=5, zorder=4)
    for (c, r), gid in zip(sk.pulleys, ("pulley_proximal", "pulley_distal")):
        ax.add_patch(Circle(c, r, fill=False, ls="--", lw=1, color="tab:olive", gid=gid, zorder=2,
                            label="pulley pitch circles" if gid == "pulley_proximal" else None))
    if sk.tendon:
        ax.plot(*np.array(sk.tendon).T, "-", color="tab:olive", lw=1.3, gid="tendon", zorder=3.5,
                label="tendon (inside the phalanges)")
    for pts in sk.stages:
        ax.plot(*np.array(pts).T, "-o", color="tab:purple", lw=1.5, ms=3, gid="linkage",
                label="crank a, coupler b, output c", zorder=2)
    for j, pts, ks, at in sk.springs:
        ax.plot(*np.array(pts).T, "-", color="tab:pink", lw=1.1, gid=part_id("spring", j, sk.n), zorder=4.5,
                label=f"torsion spring at joint {j}")
        if label_springs:
            ax.text(*at, spring_text(j, sk.n, ks), fontsize=8, ha="center", va="center", color="#a8447f", zorder=6,
                    gid=f"{part_id('spring', j, sk.n)}_label",
                    bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.8))
    for _, rr, lo, hi in sk.limits:
        ax.add_patch(Arc(sk.O1, 2 * rr, 2 * rr, theta1=math.degrees(theta1 + lo), theta2=math.degrees(theta1 + hi),
                         color="tab:cyan", lw=1.2, ls="-.", gid="joint_limits",
                         label=f"θ2 limits {math.degrees(lo):.4g}..{math.degrees(hi):.4g} deg"))
        for a in (lo, hi):
            ax.plot(*np.c_[O1, O1 + rr * np.array([math.cos(theta1 + a), math.sin(theta1 + a)])], ":",
                    color="tab:cyan", lw=1)
    if sk.obj is not None:
        ax.add_patch(Circle(sk.obj[0], sk.obj[1], color="#f2dca0", ec="#b08a2e", lw=1.2, gid="object", zorder=1,
                            label=f"object ⌀{obj.diameter * MM:.4g} mm"))
    for f in sk.forces:
        col = f.colour
        ax.annotate("", xy=f.end, xytext=f.start, arrowprops=dict(arrowstyle="-|>", color=col, lw=2),
                    zorder=5).set_gid(f"force_{f.name}")
        ax.plot([], [], ls="none", marker=r"$\rightarrow$", ms=12, color=col,
                label=f"{f.name} = {f.force:.4g} N" + ("" if f.force >= 0 else " (pulls: < 0)"))
        ax.plot(*f.contact, "o", color="k", ms=3.5, zorder=5)
        if label_forces:  # the name beside the arrow, off the phalanx; the value is in the legend
            ax.text(*f.label_at, f.name, fontsize=9, ha="center", va="center", color=col, zorder=6,
                    bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.8))
    if contact is not None:
        ax.set_title(f"k1 = {contact.k1 * MM:.4g} mm, k2 = {contact.k2 * MM:.4g} mm, θ2 = "
                     f"{math.degrees(contact.theta2):.4g}°  (arrows {sk.scale:.3g} mm/N)")
    x0, y0, x1, y1 = sk.bounds
    if sk.palm is not None:
        ax.axhline(sk.palm, color="k", lw=2, gid="palm", label=f"palm y = {sk.palm:.4g} mm", zorder=1)
        ax.axhspan(y0, sk.palm, color="#dddddd", zorder=0)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm] (base frame, origin O)")
    ax.set_ylabel("y [mm]")
    ax.grid(alpha=0.25)
    return ax


def finger_figure(design, contact=None, theta1: float = 0.0, obj=None, palm=None):
    """A Figure of the finger at a contact situation, in mm (see `draw_finger`)."""
    fig = Figure(figsize=(7.5, 5))
    ax = fig.subplots()
    draw_finger(ax, design, contact, theta1, obj, palm)
    _outside_legend(ax)
    return fig


def draw_forces(ax, design, contacts, n: int = 361, bounds=(None, None)):
    """f1 (solid) and f2 (dashed) against θ2 at each contact's (k1, k2), over where the finger can be;
    each contact's θ2 marked, the joint limits drawn, and shaded where that contact's f1 < 0. A contact whose
    curve lies on another's (within ON_ANOTHER of the axis' span over half the range) is dashed so that those below
    show through its gaps, marked with dots and said so in the legend; the force ``bounds`` (min, max) [N] are
    drawn."""

    th = theta2_samples(design, n)
    deg = np.degrees(th)
    curves = []  # (f1, f2) per contact [N] over th
    for c in contacts:
        f1, f2 = design.forces(c.k1, c.k2, th)
        curves.append((f1, np.broadcast_to(f2, th.shape)))
    ys = [float(v) for pair in curves for f in pair for v in (np.nanmin(f), np.nanmax(f))] + \
        [0.0] + [b for b in bounds if b is not None]
    near = ON_ANOTHER * max(max(ys) - min(ys), 1e-12)  # of the axis' span: about a line's width
    for i, (c, (f1, f2)) in enumerate(zip(contacts, curves)):
        col = CONTACT_COLOURS[i % len(CONTACT_COLOURS)]
        for k, (f, solid) in enumerate(((f1, "-"), (f2, "--"))):
            # on m curves of its kind drawn before: dashes whose gaps show them (f1's every 4 + 4m pt, f2's 2 + 3m), dots
            on = [j for j in range(i) if np.mean(np.abs(curves[j][k] - f) < near) >= 0.5]  # over half the range
            m = len(on)
            ls = solid if not m else ((4 * (m - 1), (4, 4 * m)) if k == 0 else (3 * (m - 1), (1.5, 1.5 + 3 * m)))
            style = dict(marker="o", markevery=(i * 7 % 40, 40), ms=3.5) if m else {}
            note = f" (on contact {on[0]}'s)" if m else ""
            ax.plot(deg, f, ls=ls, color=col, label=f"f{k + 1}, contact {i}{note}", gid=f"f{k + 1}_contact_{i}",
                    **style)
        if np.any(f1 < 0):
            ax.fill_between(deg, 0, 1, where=f1 < 0, transform=ax.get_xaxis_transform(), color=col, alpha=0.1, lw=0,
                            label=f"f1 < 0 at contact {i} (closing-ejection side)", gid=f"f1_negative_{i}")
        ax.axvline(math.degrees(c.theta2), color=col, ls=":", lw=1, gid=f"target_{i}")
        a, b = (float(f) for f in design.forces(c.k1, c.k2, c.theta2))
        ax.plot([math.degrees(c.theta2)] * 2, [a, b], "o", color=col, ms=4,
                label=f"contact {i}: θ2 = {math.degrees(c.theta2):.4g}°")
    if design.finger.limited:
        for j, a in enumerate((design.finger.theta2_min, design.finger.theta2_max)):
            ax.axvline(math.degrees(a), color="k", ls="-.", lw=1, gid=f"joint_limit_{j}",
                       label="joint limits" if j == 0 else None)
    for b, name in zip(bounds, ("min", "max")):
        if b is not None:
            ax.axhline(b, color="tab:red", lw=1, ls="--", gid=f"force_bound_{name}", label=f"force bound ({name}) {b:g} N")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("θ2 [deg]")
    ax.set_ylabel("contact force [N]")
    ax.grid(alpha=0.25)
    return ax


@styled
def forces_figure(design, contacts, bounds=(None, None)):
    """A Figure of f1 and f2 [N] against θ2 for each contact's (k1, k2), with the force ``bounds`` [N]."""
    fig = Figure(figsize=(8, 4))
    ax = fig.subplots()
    draw_forces(ax, design, contacts, bounds=bounds)
    ax.set_title("contact forces against θ2 at each contact's k1, k2")
    _outside_legend(ax)
    return fig


CAPTION = ("Arrows: the way the contact point slides once the proximal contact is lost.  "
           "Dotted lines: trajectories, the circles |OP| = d.")


def _stability_of(x):
    """The Stability a grasp-state picture draws: of an Analysis, of a Stability, or (a convenience) of a Design,
    analysed here; InputError where it is not defined."""
    from ..analysis.analysis import Analysis, Stability, stability

    if isinstance(x, Stability):
        return x
    st, why = (x.stability, x.stability_why_not) if isinstance(x, Analysis) else stability(x)
    if st is None:
        raise InputError("stability", None, f"is not defined for this finger ({why})", "draw its forces instead")
    return st


def draw_grasp_state_plane(ax, stability, trajectories: int = 7):
    """The grasp-state plane the analysis computed (``stability``: a Stability, or the Analysis holding it): regions
    by fate, the equilibrium curve, and contact trajectories (level sets of d) with arrows; μ* and its parts in the
    title. Returns the legend handles of the fates present."""
    m = _stability_of(stability)
    design, p = m.design, m.plane
    th, k2 = np.degrees(p.theta2), p.k2 / design.l2
    ax.pcolormesh(th, k2, p.fate.T, cmap=ListedColormap(FATE_COLOURS), vmin=-0.5, vmax=4.5, shading="nearest",
                  gid="fates", rasterized=True)  # a vector mesh of 14,400 cells takes 3 s to write to a PDF
    ax.plot(np.degrees(p.equilibrium_theta2), p.equilibrium_k2 / design.l2, ".", ms=1.5, color="navy",
            gid="equilibrium_curve")
    ax.plot([], [], "-", color="navy", lw=2, label="equilibrium curve f1 = 0")
    TH, K2 = np.meshgrid(p.theta2, p.k2, indexing="ij")
    px, py = contact_point(K2, TH, design.l1)
    d = np.hypot(px, py)
    levels = np.linspace(d[p.fate != 0].min(), d[p.fate != 0].max(), trajectories + 2)[1:-1]
    cs = ax.contour(th, k2, d.T, levels=levels, colors="k", linestyles="dotted", linewidths=0.8)
    cs.set_gid("trajectories")
    # arrows: the direction of motion on each trajectory, (θ̇2, k̇2) ∝ −f1 (k2 + l1 cos θ2, l1 k2 sin θ2)
    sel = (slice(None, None, max(1, len(p.theta2) // 18)), slice(None, None, max(1, len(p.k2) // 9)))
    t, k = TH[sel], K2[sel]
    ok = p.fate[sel] != 0
    R, T2 = design.R(t[:, 0])[:, None], design.T2(t[:, 0])[:, None]
    s = -np.sign(proximal_moment(k, t, design.l1, R, T2, design.torque))
    u, v = s * (k + design.l1 * np.cos(t)), s * design.l1 * k * np.sin(t)
    u, v = np.degrees(u) / 360, v / design.l2  # plot units (deg, k2/l2), then normalised
    n = np.hypot(u, v) + 1e-300
    ax.quiver(np.degrees(t)[ok], (k / design.l2)[ok], (u / n)[ok], (v / n)[ok], angles="uv", pivot="mid",
              scale=40, width=0.003, color="k", gid="directions")
    present = sorted(set(np.unique(p.fate).tolist()) - {0})
    handles = [Patch(color=FATE_COLOURS[c], label=FATE_LABELS[c]) for c in present]
    ax.set_xlabel("θ2 [deg]")
    ax.set_ylabel("k2 / l2")
    ax.set_ylim(0, 1)
    ax.set_title(f"μ* = {m.mu_star:.3f}  (closing-ejection {m.closing_ejection:.3f}, opening-ejection "
                 f"{m.opening_ejection:.3f}, never settles {m.never_settles:.3f})")
    return handles + ax.get_legend_handles_labels()[0]


@styled
def grasp_state_plane_figure(stability, trajectories: int = 7, title: str | None = None):
    """A Figure of the grasp-state plane (paper Fig. 6) of ``stability`` (a Stability, an Analysis, or a 2-phalanx
    Design analysed here): the fates over W, the equilibrium curve and sample trajectories, μ* in the title."""
    fig = Figure(figsize=(8.5, 4.8))
    ax = fig.subplots()
    handles = draw_grasp_state_plane(ax, stability, trajectories)
    if title:
        ax.set_title(plain(title) + "\n" + ax.get_title())
    _outside_legend(ax, handles=handles)
    fig.text(0.01, -0.02, CAPTION, fontsize=8.5, ha="left", va="top", gid="caption")
    return fig


def axis_label(name: str, kind: str | None) -> tuple[str, float]:
    """The label of an atlas axis with its unit, and the factor from SI to that unit."""
    if kind in (None, "ratio"):
        return name.replace("_", " "), 1.0
    unit, k = DISPLAY[kind]
    return f"{name.replace('_', ' ')} [{unit}]", k


@styled
def contour_figure(x, y, Z, xlabel, ylabel, title, mark=None, levels=None, extra=None, metric: str = "mu_star",
                   xkind=None, ykind=None):
    """A map of Z[i, j] over (x[j], y[i]) with a labelled colourbar and valued contour lines, or a
    two-colour map for a boolean metric. ``mark`` = (x, y) of the current design (SI)."""
    name, unit = METRIC_LABELS.get(metric, (metric, ""))
    xl, kx = axis_label(xlabel, xkind)
    yl, ky = axis_label(ylabel, ykind)
    x, y = np.asarray(x) * kx, np.asarray(y) * ky
    fig = Figure(figsize=(8, 5))
    ax = fig.subplots()
    if metric == "closing_ejection_free":
        cmap = ListedColormap(["#f4a582", "#cfe8cf"])
        ax.pcolormesh(x, y, Z, cmap=cmap, vmin=0, vmax=1, shading="nearest", gid="map")
        handles = [Patch(color="#cfe8cf", label="free of closing-ejection"),
                   Patch(color="#f4a582", label="closing-ejection possible")]
    else:
        finite = Z[np.isfinite(Z)]
        span = float(np.ptp(finite)) if finite.size else 0.0
        if not finite.size:  # nothing can be built: a blank map that says so
            ax.pcolormesh(x, y, np.zeros_like(Z), cmap=ListedColormap(["white"]), shading="nearest", gid="map")
            ax.text(0.5, 0.5, "no design in this sweep can be built", transform=ax.transAxes, ha="center",
                    va="center", gid="no_design")
            handles = []
        elif span <= 1e-9 * max(1.0, float(np.abs(finite).max())):  # a constant map: say so
            v = float(finite.mean())
            ax.pcolormesh(x, y, np.where(np.isfinite(Z), 0.0, np.nan), cmap=ListedColormap(["#9ecae1"]),
                          shading="nearest", gid="map")
            handles = [Patch(color="#9ecae1", label=f"{name} = {v:.4g}{' ' + unit if unit else ''} everywhere "
                                                    "(constant over this sweep)")]
        else:
            cs = ax.contourf(x, y, Z, levels=levels or 20, cmap="viridis")
            cs.set_gid("map")
            cb = fig.colorbar(cs, ax=ax, pad=0.02)
            cb.formatter.set_useOffset(False)
            cb.update_ticks()
            cb.set_label(name + (f" [{unit}]" if unit else " (dimensionless)"))
            lines = ax.contour(x, y, Z, levels=cs.levels[::4], colors="k", linewidths=0.5)
            ax.clabel(lines, fmt="%.3g", fontsize=8)
            handles = []
    if np.isnan(Z).any():
        handles.append(Patch(fc="white", ec="0.5", label="cannot be built (blank)"))
    if extra:
        extra(ax)
    if mark is not None:
        ax.plot(mark[0] * kx, mark[1] * ky, "r*", ms=13, mec="w", label="current design", gid="current_design")
    handles += ax.get_legend_handles_labels()[0]
    if handles:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, frameon=False)
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    ax.set_title(f"{name}: {plain(title)}" if metric else plain(title))
    return fig


@styled
def line_figure(x, z, xlabel, metric, title, mark=None, xkind=None):
    """An atlas along one axis."""
    name, unit = METRIC_LABELS.get(metric, (metric, ""))
    xl, kx = axis_label(xlabel, xkind)
    fig = Figure(figsize=(7, 3.8))
    ax = fig.subplots()
    ax.plot(np.asarray(x) * kx, z, "-", gid="map", label=name)
    if mark is not None:
        ax.axvline(mark * kx, color="r", ls="--", label="current design", gid="current_design")
    ax.set_xlabel(xl)
    ax.set_ylabel(name + (f" [{unit}]" if unit else " (dimensionless)"))
    ax.set_title(f"{name}: {plain(title)}")
    ax.grid(alpha=0.25)
    _outside_legend(ax)
    return fig


@styled
def isotropic_surface_figure(surface, l1: float, l2: float, title: str):
    """The isotropic surface f1 = f2 in (k1, k2, θ2) (paper Fig. 5)."""
    fig = Figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    K2, TH = np.meshgrid(surface.k2 / l2, np.degrees(surface.theta2))
    K1 = np.where(surface.on_phalanx, surface.k1 / l1, np.nan)
    ax.plot_surface(K1, K2, TH, cmap="viridis", edgecolor="none")
    ax.set_xlabel("k1 / l1")
    ax.set_ylabel("k2 / l2")
    ax.set_zlabel("θ2 [deg]")
    ax.set_title(plain(title))
    return fig


@styled
def save(fig, path: str | Path, tight: bool = True) -> Path:
    """Write a figure atomically, in the format of the file's suffix (png, svg or pdf); ``tight``
    crops it to its content (a report page keeps its paper size)."""

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    box = "tight" if tight else None
    with FIGURE_LOCK:
        return atomic(path, lambda tmp: fig.savefig(tmp, dpi=130, bbox_inches=box, format=path.suffix[1:]))


def _contacts_or_default(inp):

    d = inp.design
    return inp.contacts or [Contact(d.l1 / 2, d.l2 / 2, 0.0)]


@styled
def analysis_plots(inp, analysis, out_dir: str | Path, fmt: str = "png", bounds=(None, None)) -> list[Path]:
    """`synth analyze --plot DIR`: the finger at each contact (with its object), f1 and f2 vs θ2 (with the force
    ``bounds`` [N] of a design's requirements), and the grasp-state plane; for n phalanges, the chain at each contact
    with its forces and the box's loss of contact."""
    d = inp.design
    if d.n > 2:
        contacts, box = phalanx_figures(analysis)
        out = [save(contacts, Path(out_dir) / f"phalanges_contacts.{fmt}"),
               save(box, Path(out_dir) / f"phalanges_box.{fmt}")]
        if analysis.stability is not None:
            out.append(save(grasp_state_plane_figure(analysis.stability, title=_pair_title(d.n)),
                            Path(out_dir) / f"distal_pair_grasp_state_plane.{fmt}"))
        return out
    out = []
    for i, c in enumerate(inp.contacts):
        obj = inp.object_at(c)
        out.append(save(finger_figure(d, c, obj[1] if obj else 0.0, obj[0] if obj else None, inp.palm),
                        Path(out_dir) / f"finger_contact_{i}.{fmt}"))
    if not inp.contacts:
        out.append(save(finger_figure(d, None, 0.0, None, inp.palm), Path(out_dir) / f"finger.{fmt}"))
    out.append(save(forces_figure(d, _contacts_or_default(inp), bounds), Path(out_dir) / f"forces_vs_theta2.{fmt}"))
    out.append(save(grasp_state_plane_figure(analysis), Path(out_dir) / f"grasp_state_plane.{fmt}"))
    return out


def _pair_title(n: int) -> str:
    return f"distal pair: phalanges {n - 1} and {n}, {held_phalanges(n)} held"


def _rows_block(fig, top: float, heads, rows, widths, fs: float = 7.5, colours=None) -> float:
    """Rows of text in columns (figure fraction ``widths``, starting at x = 0.07) from ``top`` down, each cell wrapped
    to its column so that no text runs into another; returns the y below the last row."""
    import textwrap

    line = fs * 1.45 / 72 / fig.get_figheight()  # one text line, as a fraction of the figure's height
    x0 = [0.07 + sum(widths[:i]) for i in range(len(widths))]
    chars = [max(8, int(w * fig.get_figwidth() * 72 / (0.55 * fs))) for w in widths]
    y = top
    table = [heads, *rows] if heads else list(rows)
    for r, row in enumerate(table):
        cells = [textwrap.wrap(str(c), n) or [""] for c, n in zip(row, chars)]
        for j, lines in enumerate(cells):
            head = bool(heads) and r == 0
            colour = "k" if colours is None or head else colours[r - bool(heads)][j]
            fig.text(x0[j], y, "\n".join(lines), fontsize=fs, va="top", ha="left", color=colour,
                     fontweight="bold" if head else "normal", linespacing=1.25)
        y -= line * max(len(c) for c in cells) + 0.35 * line
        if head:
            fig.add_artist(matplotlib.lines.Line2D([0.07, 0.07 + sum(widths)], [y + 0.2 * line] * 2, lw=0.6, color="0.4"))
    return y


PAGE = (8.27, 11.69)  # A4 portrait [in]
LEFT, RIGHT, TOP, BOTTOM = 0.07, 0.95, 0.965, 0.04  # the text area, as fractions of the page
REPORT_LEGEND_PT = 8.0  # legends of the report's figures: no smaller
ON_ANOTHER = 0.015  # a force curve this share of the axis' span from another over half the range lies on it
FILL = 0.9  # the share of the text area the report's last page is filled to where its panels can grow


def _wrapped(fig, y: float, text: str, fs: float, **kw) -> float:
    """``text`` from ``y`` down, wrapped to the page's text width at ``fs`` pt; returns the y below it."""
    import textwrap

    chars = max(20, int((RIGHT - LEFT) * PAGE[0] * 72 / (0.55 * fs)))
    lines = textwrap.wrap(text, chars) or [""]
    fig.text(LEFT, y, "\n".join(lines), fontsize=fs, va="top", ha="left", linespacing=1.25, **kw)
    return y - len(lines) * fs * 1.25 * 1.15 / 72 / PAGE[1]


def _summary(fig, title: str, verdict: str, meta: str, rows, widths, checks, heading: str, lines) -> float:
    """A report's first page (A4), from the top: the title and the verdict (each wrapped to the page), ``meta``, the
    key numbers (name, value, what it means) in columns of ``widths``, the checks met (green) or not (red), and
    ``lines`` under ``heading`` if any; returns the y below it."""
    y = _wrapped(fig, TOP, title, 13, gid="report_title")
    y = _wrapped(fig, y - 0.006, verdict, 9, gid="verdict", color="tab:red" if verdict.startswith("NO DESIGN") else "k")
    y = _wrapped(fig, y - 0.002, meta, 8, color="0.3")
    y = _rows_block(fig, y - 0.012, ("quantity", "value", "what it means"), rows, widths)
    fig.text(LEFT, y - 0.012, "checks", fontsize=10, va="top", fontweight="bold")
    ok = [("tab:green" if met else "tab:red") for _, met, _, _ in checks]
    y = _rows_block(fig, y - 0.035, ("check", "met", "value", "bound"),
                    [(n, "yes" if m else "NO", v, b) for n, m, v, b in checks], (0.5, 0.06, 0.16, 0.16),
                    colours=[("k", c, "k", "k") for c in ok])
    if lines:
        fig.text(LEFT, y - 0.012, heading, fontsize=10, va="top", fontweight="bold")
        y = _rows_block(fig, y - 0.035, None, [(w,) for w in lines], (RIGHT - LEFT,))
    return y


def _report_legend(ax, **kw):
    return _outside_legend(ax, fontsize=REPORT_LEGEND_PT, **kw)


def _panels(inp, analysis, contacts, bounds) -> list[tuple[str, float, object]]:
    """The report's figures after its summary, in order: (heading, height as a fraction of the page, draw(fig, top,
    height)). Two drawings of the finger a row; for 2 phalanges the forces against θ2 and the grasp-state plane, for
    n the box's loss of contact and the distal pair's plane where it is defined."""
    d = inp.design
    out = []
    per_row = 3 if len(contacts) >= 3 else 2  # three or more: smaller drawings, so the rest fits on fewer pages
    width, row_h = (0.25, 0.22) if per_row == 3 else (0.38, 0.25)
    rows = [contacts[i:i + per_row] for i in range(0, len(contacts), per_row)] if contacts else [[None]]
    for r, row in enumerate(rows):
        def draw(fig, top, h, row=row, first=r * per_row):
            for k, c in enumerate(row):
                ax = fig.add_axes([LEFT + 0.04 + k * (RIGHT - LEFT) / per_row, top - h + 0.035, width, h - 0.07],
                                  gid=f"contact_{first + k}")
                if d.n > 2:
                    draw_phalanges(ax, d, c, _arrow_scale(analysis), first + k)
                else:
                    _draw_pair_contact(ax, inp, c, first + k)
                ax.tick_params(labelsize=7)
                ax.xaxis.label.set_fontsize(7.5)
                ax.yaxis.label.set_fontsize(7.5)
                ax.title.set_fontsize(8)
        head = ("the finger at each contact" + ("" if d.n == 2 else " (blue: pushes; red: would pull)")) if r == 0 \
            else ""
        out.append((head, row_h, draw))
    if d.n == 2:
        def forces(fig, top, h):
            ax = fig.add_axes([LEFT + 0.05, top - h + 0.045, 0.5, h - 0.075], gid="forces")
            draw_forces(ax, d, contacts, bounds=bounds)
            ax.set_title("contact forces against θ2 at each contact's k1, k2", fontsize=9)
            _report_legend(ax)
        entries = 2 * max(1, len(contacts)) + 3 + sum(b is not None for b in bounds)
        out.append(("forces", max(0.25, entries * REPORT_LEGEND_PT * 1.5 / 72 / PAGE[1] + 0.08), forces))
    elif analysis.box is not None:
        def box(fig, top, h):
            ax = fig.add_axes([LEFT + 0.05, top - h + 0.04, 0.5, h - 0.07], gid="box")
            draw_loss_of_contact(ax, analysis)
            ax.title.set_fontsize(8)
            _report_legend(ax)
        out.append(("loss of contact over the kappa box", 0.26, box))
    if analysis.stability is not None:
        def plane(fig, top, h):
            ax = fig.add_axes([LEFT + 0.05, top - h + 0.07, 0.5, h - 0.1], gid="grasp_state_plane")
            handles = draw_grasp_state_plane(ax, analysis.stability)
            if d.n > 2:
                ax.set_title(_pair_title(d.n) + "\n" + ax.get_title(), fontsize=8)
                ax.set_xlabel(f"θ{d.n} [deg] (the pair's θ2)")
                ax.set_ylabel(f"k{d.n} / l{d.n} (the pair's k2/l2)")
            ax.title.set_fontsize(8)
            _report_legend(ax, handles=handles)
            _caption(fig, top - h + 0.03, CAPTION)
        out.append(("stability: the grasp-state plane", 0.31, plane))
    return out


def _caption(fig, y: float, text: str) -> None:
    import textwrap

    fig.text(LEFT + 0.02, y, "\n".join(textwrap.wrap(text, 120)), fontsize=7.5, va="top", ha="left")


def _layout(first_free: float, panels) -> list[list[tuple[int, float, float]]]:
    """Pages of (panel index, top, height), the panels placed top down (the first page below its summary, at
    ``first_free``); a last page that would be less than FILL full has its panels enlarged towards it (up to 1.3×, a
    figure alone on it up to 2×)."""
    pages, page, y, first = [], [], first_free, True
    for i, (_, h, _) in enumerate(panels):
        need = h + 0.03  # with its heading
        if y - need < BOTTOM and (page or first):
            pages.append(page)
            page, y, first = [], TOP - 0.03, False
        page.append((i, y - 0.03, h))
        y -= need
    pages.append(page)
    if len(pages) > 1 and pages[-1]:
        used = sum(h + 0.03 for _, _, h in pages[-1])
        avail = TOP - 0.03 - BOTTOM
        if used < FILL * avail:
            k = min(1.3 if len(pages[-1]) > 1 else 2.0, FILL * avail / used)  # one figure alone may grow more
            y, scaled = TOP - 0.03, []
            for i, _, h in pages[-1]:
                scaled.append((i, y - 0.03, h * k))
                y -= h * k + 0.03
            pages[-1] = scaled
    return pages


@styled
def report_pdf(inp, analysis, rows, title: str, path: str | Path, checks=(), notes=(), meta: str = "",
               bounds: tuple[float | None, float | None] = (None, None), verdict: str = "") -> Path:
    """A design-review report (A4, several pages) of a finger file ``inp`` and its ``analysis``: the title, the
    ``verdict`` (e.g. "NO DESIGN: ..."), the key numbers with what each means, the checks (the requirements of a
    design, or the analysis's own checks) met or not, and ``notes`` (the warnings, or what is not covered for n
    phalanges); then, flowing on from the first page, the finger at every contact and object, for 2 phalanges f1
    and f2 against θ2 with the force ``bounds`` [N] and the grasp-state plane, for n the box's loss of contact and
    the distal pair's plane where it is defined. Every text stays on its page; legends are 8 pt."""
    from matplotlib.backends.backend_pdf import PdfPages

    title, meta = plain(title), plain(meta)
    d = inp.design
    contacts = _contacts_or_default(inp) if d.n == 2 else list(analysis.contacts)
    heading = "warnings" if d.n == 2 else "not covered for n phalanges"
    widths = (0.22, 0.2, 0.46) if d.n == 2 else (0.25, 0.22, 0.41)
    panels = _panels(inp, analysis, contacts, bounds)

    def write(tmp):
        first = Figure(figsize=PAGE)
        y = _summary(first, title, verdict, meta, rows, widths, checks, heading,
                     [f"- {w}" if d.n > 2 else w for w in notes])
        pages = _layout(y - 0.02, panels)
        with PdfPages(tmp) as pdf:
            for p, placed in enumerate(pages):
                fig = first if p == 0 else Figure(figsize=PAGE)
                if p > 0:
                    _wrapped(fig, TOP, f"{title} (page {p + 1})", 9, color="0.3")
                for i, top, h in placed:
                    head, _, draw = panels[i]
                    if head:
                        fig.text(LEFT, top + 0.025, head, fontsize=10, va="top", fontweight="bold")
                    draw(fig, top, h)
                pdf.savefig(fig)

    path = Path(path)
    return atomic(path, write)


def _draw_pair_contact(ax, inp, c, i: int) -> None:
    """A 2-phalanx finger at contact ``c`` (its object, the palm, the forces) titled with θ2, f1 and f2."""
    d = inp.design
    obj = inp.object_at(c) if c is not None else None
    draw_finger(ax, d, c, obj[1] if obj else 0.0, obj[0] if obj else None, inp.palm, label_forces=True,
                label_springs=False)  # too small for its label: the key numbers give ks
    f1, f2 = (float(x) for x in d.forces(c.k1, c.k2, c.theta2)) if c is not None else (0, 0)
    ax.set_title(f"contact {i}" + (" (object)" if obj else "") +
                 f": θ2 = {math.degrees(c.theta2):.4g}°\nf1 = {f1:.4g} N, f2 = {f2:.4g} N"
                 if c is not None else "θ2 = 0", fontsize=8)


@styled
def robust_figures(r):
    """(histograms, tornado) of `synth robust` (a `synth.synthesis.robust.RobustResult`): the key quantities over
    the samples with the nominal value and the worst-case interval marked, and the scaled sensitivities ranked
    per quantity."""
    qs = r.quantities
    keys = [k for k in ("mu_star", "closing_ejection_margin", "assembly_margin") if k in qs]
    keys += [k for k in qs if k not in keys]  # every quantity the table reports, f1 − f2 included
    cols = 3
    rows = -(-len(keys) // cols)
    hist = Figure(figsize=(4.2 * cols, 3.2 * rows))
    axes = hist.subplots(rows, cols, squeeze=False)
    for ax, k in zip(axes.flat, keys):
        q, v = qs[k], np.asarray(r.values[k], float)
        v = v[np.isfinite(v)]
        unit = f" [{q.unit}]" if q.unit else ""
        ax.hist(v, bins=40, color="#9ecae1", gid=f"hist_{k}", label="samples")
        ax.axvline(q.nominal, color="k", lw=1.5, gid=f"nominal_{k}", label="nominal")
        w = q.worst_case
        if w.lo is not None:
            ax.axvspan(w.lo, w.hi, color="tab:red", alpha=0.12, gid=f"worst_{k}", label="worst-case interval")
            for x in (w.lo, w.hi):
                ax.axvline(x, color="tab:red", ls="--", lw=1)
        ax.set_title(METRIC_LABELS.get(k, (k,))[0] + unit, fontsize=9.5)
        ax.tick_params(labelsize=8)
        ax.xaxis.set_major_locator(MaxNLocator(5))
    for ax in list(axes.flat)[len(keys):]:
        ax.axis("off")
    hist.legend(*axes.flat[0].get_legend_handles_labels(), loc="lower center", ncol=3, frameon=False)
    hist.tight_layout(rect=(0, 0.06, 1, 1))
    tor = Figure(figsize=(4.2 * cols, 2.6 * rows))
    axes = tor.subplots(rows, cols, squeeze=False)
    for ax, k in zip(axes.flat, keys):
        sens = sorted(qs[k].sensitivity.items(), key=lambda kv: abs(kv[1]))
        names, vals = [n.replace("_", " ") for n, _ in sens], [x for _, x in sens]
        ax.barh(names, vals, color=["tab:red" if x > 0 else "tab:blue" for x in vals], gid=f"tornado_{k}")
        ax.axvline(0, color="k", lw=0.6)
        if not any(abs(x) > 1e-12 for x in vals):  # say why the panel is empty
            ax.text(0.5, 0.5, "no change over any band\n(" + ("mu* is piecewise constant here: the bands move no "
                    "fate boundary" if k == "mu_star" else "this quantity does not depend on the toleranced "
                    "parameters") + ")", transform=ax.transAxes, ha="center", va="center", fontsize=7.5,
                    color="0.3", gid=f"tornado_{k}_empty")
        unit = f" [{qs[k].unit}]" if qs[k].unit else ""
        ax.set_title(f"{METRIC_LABELS.get(k, (k,))[0]}: change over one band{unit}", fontsize=9)
        ax.tick_params(labelsize=8)
        ax.xaxis.set_major_locator(MaxNLocator(5))
    for ax in list(axes.flat)[len(keys):]:
        ax.axis("off")
    tor.legend(handles=[Patch(color="tab:red", label="the quantity rises with the parameter"),
                        Patch(color="tab:blue", label="the quantity falls as the parameter rises")],
               loc="lower center", ncol=2, frameon=False, fontsize=8)
    tor.tight_layout(rect=(0, 0.05, 1, 1))
    return hist, tor


@styled
def pareto_figure(r, free: list[str]):
    """The front of a `synth.synthesis.pareto.ParetoFront` (first two objectives; a third as colour), the knee
    marked, and a side table of each point's free parameters, numbered as the points."""

    names = [o.name for o in r.objectives]
    scale = {"length": (MM, "mm")}

    def col(n):
        k, u = scale.get(n, (1.0, r.objectives[names.index(n)].unit))
        return np.array([p.objectives[n] for p in r.points]) * k, u

    (x, ux), (y, uy) = col(names[0]), col(names[1])
    fig = Figure(figsize=(11, 5))
    ax = fig.add_axes([0.07, 0.12, 0.5, 0.78])
    colour = {"c": col(names[2])[0], "cmap": "viridis"} if len(names) > 2 else {"color": "tab:blue"}
    sc = ax.scatter(x, y, s=30, zorder=3, gid="front", label="verified non-dominated points", **colour)
    ax.plot(x, y, "-", color="0.7", lw=1, zorder=2)
    if len(names) > 2:
        cb = fig.colorbar(sc, ax=ax, pad=0.02)
        cb.set_label(f"{names[2]} [{col(names[2])[1]}]" if col(names[2])[1] else names[2])
    k = r.knee
    ax.plot(x[k], y[k], "*", ms=16, color="tab:red", mec="w", zorder=4, gid="knee", label="knee")
    for i, (a, b) in enumerate(zip(x, y)):
        ax.annotate(str(i), (a, b), textcoords="offset points", xytext=(5, 4), fontsize=8)
    ax.set_xlabel(f"{names[0]} ({r.objectives[0].sense})" + (f" [{ux}]" if ux else ""))
    ax.set_ylabel(f"{names[1]} ({r.objectives[1].sense})" + (f" [{uy}]" if uy else ""))
    ax.grid(alpha=0.25)
    for axis in (ax.xaxis, ax.yaxis):
        axis.get_major_formatter().set_useOffset(False)  # no "1e-12+4.7269": the values themselves
    if not r.trade_off:
        ax.set_title(f"no trade-off between {names[0]} and {names[1]}: one design is best on both", fontsize=9)
        ax.text(0.5, 0.5, f"{len(x)} verified point{'s' * (len(x) != 1)}, all the same design\n"
                f"{names[0]} = {x[0]:.4g} {ux}, {names[1]} = {y[0]:.4g} {uy}", transform=ax.transAxes,
                ha="center", va="center", fontsize=9, gid="no_trade_off")
    else:
        ax.set_title(f"Pareto front, hypervolume {r.hypervolume:.4g}")
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.1), ncol=2, frameon=False)
    tab = fig.add_axes([0.62, 0.05, 0.36, 0.85], gid="designs")
    tab.axis("off")
    d0 = r.points[0].design
    cols = [axis_label(f, lookup(f, d0.n, d0.transmission.kind).kind) for f in free]  # (label with unit, factor)
    rows = [[str(i)] + [f"{p.value(f) * k:.4g}" for f, (_, k) in zip(free, cols)] for i, p in enumerate(r.points)]
    heads = ["#"] + ["\n".join(label.replace(" [", "\n[").split("\n")) for label, _ in cols]  # unit on its own line
    t = tab.table(cellText=rows, colLabels=heads, loc="upper center", cellLoc="right")
    t.auto_set_font_size(False)
    t.set_fontsize(7.5)
    for (row, _), cell in t.get_celld().items():
        if row == 0:
            cell.set_height(cell.get_height() * 2.2)  # two-line headers
    tab.set_title("design parameters of each point", fontsize=9)
    return fig


@styled
def phalanx_figures(analysis) -> tuple:
    """An n-phalanx finger (its Analysis): the finger at each contact with every phalanx force drawn as an arrow
    along its normal (red where it would pull), and the box's loss of contact per phalanx."""
    d = analysis.design
    m = max(1, len(analysis.contacts))
    fig = Figure(figsize=(4.2 * min(m, 3), 4.0 * ((m + 2) // 3)))
    scale = _arrow_scale(analysis)
    for j, c in enumerate(analysis.contacts):
        draw_phalanges(fig.add_subplot((m + 2) // 3, min(m, 3), j + 1), d, c, scale, j)
    fig.suptitle(f"{d.n}-phalanx {d.transmission.kind} finger at its contacts (blue: pushes; red: would pull)",
                 fontsize=10)
    fig.tight_layout()
    box = Figure(figsize=(6.0, 3.4))
    draw_loss_of_contact(box.add_subplot(1, 1, 1), analysis)
    return fig, box


def _arrow_scale(analysis) -> float:
    """[m/N]: the longest force arrow is 22 % of the finger's length."""
    fmax = max([abs(f) for c in analysis.contacts for f in c.forces] or [1.0])
    return 0.22 * sum(analysis.design.finger.lengths) / fmax


def draw_phalanges(ax, d, c, scale: float, j: int) -> None:
    """An n-phalanx finger at contact ``j`` (a ContactResult), each force f_i as an arrow along phalanx i's normal, ``scale``
    [m/N] long (blue: pushes; red: would pull), the forces in the title."""
    L = np.asarray(d.finger.lengths)
    phi = np.cumsum(c.theta)
    u = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    O = np.vstack([[0.0, 0.0], np.cumsum(L[:, None] * u, axis=0)])
    ax.plot(MM * O[:, 0], MM * O[:, 1], "-", color="0.35", lw=4, solid_capstyle="round", zorder=1)
    ax.plot(MM * O[:-1, 0], MM * O[:-1, 1], "o", ms=6, mfc="white", mec="0.2", zorder=2)
    for i, (k, f) in enumerate(zip(c.k, c.forces)):
        P = O[i] + k * u[i]
        nrm = np.array([-u[i][1], u[i][0]])
        start = P + nrm * scale * abs(f)
        col = force_colour(f, "phalanx")
        ax.annotate("", xy=MM * P, xytext=MM * start,
                    arrowprops={"arrowstyle": "-|>", "color": col, "lw": 1.6, "shrinkA": 0, "shrinkB": 0})
        ax.annotate(f"f{i + 1}", MM * start, textcoords="offset points", xytext=tuple(6 * nrm), fontsize=8,
                    color=col, ha="center", va="bottom" if nrm[1] >= 0 else "top")
    ax.set_aspect("equal")
    ax.margins(0.25)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(f"contact {j}: " + ", ".join(f"f{i + 1} = {f:.3g}" for i, f in enumerate(c.forces)) + " N\n"
                 f"isotropy error {c.isotropy_error:.3g} N", fontsize=9)
    ax.grid(alpha=0.3)


def draw_loss_of_contact(ax, analysis) -> None:
    """Bars per phalanx: the share of the κ box where its force is ≤ 0, and where it is the first to lose contact."""
    d, b = analysis.design, analysis.box
    x = np.arange(1, d.n + 1)
    ax.bar(x - 0.2, 100 * np.asarray(b.loses_contact), 0.4, label="force ≤ 0", color="tab:red")
    ax.bar(x + 0.2, 100 * np.asarray(b.first_to_lose), 0.4, label="first (nearest the palm) with force ≤ 0",
           color="tab:orange")
    ax.set_xticks(x, [f"phalanx {i}" for i in x] if d.n <= 4 else [str(i) for i in x])  # many: numbers only
    if d.n > 4:
        ax.set_xlabel("phalanx (1 at the palm)")
    ax.set_ylabel("share of the box [%]")
    ax.set_title(f"{box_ranges(d, b.box)}, {b.situations} situations:\nevery force > 0 on {100 * b.all_positive:.1f} %; "
                 + ("no situation with every force > 0" if b.kappa_mean is None else
                    f"κ mean {b.kappa_mean:.3g}, max {b.kappa_max:.3g}"), fontsize=9)
    _outside_legend(ax)
    ax.grid(axis="y", alpha=0.3)
