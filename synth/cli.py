"""`synth` command line. Exit codes: 0 result, 1 infeasible or unmet requirement (or a simulation that
disagrees with the analysis), 2 bad input, 130 interrupted."""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from pathlib import Path

from .errors import InputError
from .files.output import atomic, out_dir, out_file, write_text


def _finite(obj):
    """JSON has no NaN or infinity: they become null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):  # numpy scalars
        return _finite(obj.item())
    return obj


def dumps(obj) -> str:
    return json.dumps(_finite(obj), indent=2, allow_nan=False)


def _analyze(args) -> int:
    from .files.finger_file import load_analysis
    from .report import analyze, summary

    inp = load_analysis(args.file)
    plot_dir = out_dir(args.plot, "--plot") if args.plot is not None else None
    if args.report is not None:
        if not args.report.lower().endswith(".pdf"):
            raise InputError("--report", args.report, "must be a .pdf file", "e.g. --report report.pdf")
        out_file(args.report, "--report")
    report = analyze(inp)
    if plot_dir is not None:
        from .plots import analysis_plots

        report["plots"] = [str(p) for p in analysis_plots(inp, plot_dir, args.format)]
    if args.report is not None:
        from .plots import report_pdf
        from .report import key_numbers

        report["report"] = str(report_pdf(inp, key_numbers(report), Path(args.file).name, args.report))
    print(dumps(report) if args.json else summary(report))
    return 0


def _design(args) -> int:
    from .api import design
    from .files.requirements_file import load_requirements
    from .report import outcome_summary
    from .sim.mujoco import failures

    req = load_requirements(args.file)
    d = out_dir(args.out, "--out") if args.out is not None else None
    result = design(req)
    res = result.to_dict()
    bad = []
    if args.simulate and result.design is not None:
        f = result.finger_file()
        args.grasp = bool(f.objects)
        res["simulation"] = _simulation(f.design, f.contacts, args, f.objects, f.palm)
        bad = failures(res["simulation"])
        res["simulation"]["agrees"] = not bad
    if d is not None:
        write_text(d / "design.json", dumps(res))
        if result.success:
            write_text(d / "design.toml", result.toml())
        else:  # no finger file for a design that does not meet the requirements; none left from before
            (d / "design.toml").unlink(missing_ok=True)
    print(dumps(res) if args.json else outcome_summary(res))
    if not result.success:
        print(f"synth: infeasible: {result.message}", file=sys.stderr)
        return 1
    for m in bad:
        print(f"synth: simulation contradicts the design: {m}", file=sys.stderr)
    return 1 if bad else 0


def _export(args) -> int:
    from . import units
    from .files.finger_file import load_analysis

    inp = load_analysis(args.file)
    out_file(args.out, "--out")
    if args.format == "mjcf":
        from .export.mjcf import mjcf_string

        write_text(args.out, mjcf_string(inp.design, inp.contacts, inp.objects, inp.palm))
    else:
        from .export.drawing import write

        th = (units.parse(args.theta2, "angle", "--theta2") if args.theta2 is not None
              else inp.contacts[0].theta2 if inp.contacts else _default_theta2(inp.design))
        atomic(args.out, lambda tmp: write(inp.design, th, args.format, tmp))
        print(f"drawing at theta2 = {math.degrees(th):.4g} deg", file=sys.stderr)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _default_theta2(design) -> float:
    from .export.mjcf import reference_theta2

    return reference_theta2(design)


@contextlib.contextmanager
def _progress(args, total: int, unit: str):
    """A progress bar on a terminal's stderr (not with --json): yields update(done, total), or None."""
    if not total or args.json or not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=total, unit=unit, file=sys.stderr)
    try:
        yield lambda i, n: bar.update(i - bar.n)
    finally:
        bar.close()


def _simulation(design, contacts, args, objects=(), palm=None) -> dict:
    """Run the MuJoCo checks (forces, fates, grasps); print progress for fates on a terminal; the video."""
    from .sim.mujoco import check_renderer, simulate, video

    if not 0 <= args.fates <= 100_000:
        raise InputError("--fates", args.fates, "must be a whole number from 0 to 100000", "e.g. --fates 200")
    want_video = getattr(args, "video", None)
    if want_video:
        if not objects:
            raise InputError("--video", want_video, "shows the finger closing on a cylinder, and there is none",
                             'add an [[objects]] table (diameter, center) to the finger file')
        if not want_video.lower().endswith((".gif", ".mp4")):
            raise InputError("--video", want_video, "must end in .gif or .mp4", "e.g. --video grasp.gif")
        out_file(want_video, "--video")
        check_renderer(want_video)
    grasp = getattr(args, "grasp", False) or bool(want_video)
    with _progress(args, args.fates, "start") as bar:
        rep, runs = simulate(design, contacts, args.fates, args.seed, bar, objects, palm, grasp)
    if want_video:
        rep["video"] = str(atomic(want_video, lambda tmp: video(design, runs[0], tmp)))
    return rep


def _simulate(args) -> int:
    from .files.finger_file import load_analysis
    from .report import simulation_summary
    from .sim.mujoco import failures

    inp = load_analysis(args.file)
    if args.grasp and not inp.objects:
        raise InputError("--grasp", args.file, "has no [[objects]] to close on",
                         "add a cylinder: [[objects]] diameter = ..., center = [x, y]")
    rep = _simulation(inp.design, inp.contacts, args, inp.objects, inp.palm)
    bad = failures(rep)
    rep["agrees"] = not bad
    print(dumps(rep) if args.json else simulation_summary(rep))
    for m in bad:
        print(f"synth: simulation disagrees: {m}", file=sys.stderr)
    return 1 if bad else 0


MAX_ATLAS_POINTS = 1_000_000
FORMATS = ("png", "svg", "pdf")  # as synth.plots.FORMATS, without importing matplotlib at start-up


def _dask_executor(address: str):
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputError("--scheduler", address, "needs dask.distributed, which is not installed",
                         "pip install -e '.[dask]'") from None
    try:
        return Client(address, timeout=10).get_executor()
    except (OSError, TimeoutError, ValueError) as e:
        raise InputError("--scheduler", address, f"cannot be reached ({type(e).__name__}: {str(e)[:100]})",
                         "start the scheduler or check the address") from None


def _write_atlas(out, axes, Z, metric: str) -> None:
    """atlas.npz (the grid, axes and validity) and atlas.csv (one row per point), each written atomically."""
    import numpy as np

    names = [a.name for a in axes]
    grid = {"metric": metric, "x_name": names[0], "x": axes[0].values, "values": Z, "valid": np.isfinite(Z)}
    grid |= {"y_name": names[1], "y": axes[1].values} if len(axes) == 2 else {}
    atomic(out / "atlas.npz", lambda tmp: np.savez(tmp, **grid))
    lines = [",".join(names + [metric])]
    for i, row in enumerate(Z):
        for j, z in enumerate(row):
            ys = [f"{axes[1].values[i]:.10g}"] if len(axes) == 2 else []
            lines.append(",".join([f"{axes[0].values[j]:.10g}"] + ys + ["" if not np.isfinite(z) else f"{z:.10g}"]))
    write_text(out / "atlas.csv", "\n".join(lines) + "\n")


def _atlas(args) -> int:
    import time

    import numpy as np

    from .atlas import Axis, current_value, sweep
    from .files.finger_file import load_analysis

    inp = load_analysis(args.file)
    axes = [Axis.parse(v) for v in args.vary]
    if not 1 <= len(axes) <= 2:
        raise InputError("--vary", len(axes), "must be given once or twice", "vary one or two parameters")
    points = math.prod(len(a.values) for a in axes)
    if points > MAX_ATLAS_POINTS:
        raise InputError("--vary", " ".join(args.vary), f"asks for {points} designs (at most {MAX_ATLAS_POINTS})",
                         "use fewer points per axis")
    if args.resolution is not None and not 8 <= args.resolution <= 2000:
        raise InputError("--resolution", args.resolution, "must be a whole number from 8 to 2000",
                         "e.g. --resolution 100 (k2 cells of the grasp-state grid)")
    out = out_dir(args.out, "--out")
    executor = None
    if args.scheduler:
        executor = _dask_executor(args.scheduler)
    t = time.perf_counter()
    with _progress(args, points, "design") as bar:
        Z = sweep(inp, axes, args.metric, executor, bar, args.resolution)
    wall = time.perf_counter() - t
    names = [a.name for a in axes]
    _write_atlas(out, axes, Z, args.metric)
    mark = tuple(current_value(inp.design, n) for n in names)
    from .atlas import VARY
    from .plots import contour_figure, line_figure, save

    kinds = [VARY[n] for n in names]
    title = Path(args.file).name
    if len(axes) == 2:
        fig = contour_figure(axes[0].values, axes[1].values, Z, names[0], names[1], title,
                             mark=mark if all(np.isfinite(mark)) else None, metric=args.metric, xkind=kinds[0],
                             ykind=kinds[1])
    else:
        fig = line_figure(axes[0].values, Z[0], names[0], args.metric, title,
                          mark=mark[0] if np.isfinite(mark[0]) else None, xkind=kinds[0])
    plot = save(fig, out / f"atlas.{args.format}")
    finite = Z[np.isfinite(Z)]
    res = {"metric": args.metric, "vary": names, "shape": list(Z.shape), "wall_time_s": wall,
           "min": float(finite.min()) if finite.size else None, "max": float(finite.max()) if finite.size else None,
           "invalid_points": int((~np.isfinite(Z)).sum()), "grid": str(out / "atlas.npz"),
           "csv": str(out / "atlas.csv"), "plot": str(plot)}
    if args.json:
        print(dumps(res))
    else:
        unit = " N" if args.metric in ("isotropy_error", "f1", "f2") else ""
        span = "no point" if res["min"] is None else f"{res['min']:.4g}{unit} .. {res['max']:.4g}{unit}"
        print(f"{args.metric} over {' x '.join(f'{a.name} ({len(a.values)})' for a in axes)}: "
              f"{span} in {wall:.1f} s; {res['invalid_points']} points could not be built")
        print(f"wrote {res['grid']}, {res['csv']}, {res['plot']}")
    return 0


def _robust(args) -> int:
    from .files.finger_file import load_analysis
    from .report import robust_summary
    from .robust import robust

    inp = load_analysis(args.file)
    if not 16 <= args.samples <= 1_000_000:
        raise InputError("--samples", args.samples, "must be a whole number from 16 to 1000000", "e.g. --samples 2000")
    plot_dir = out_dir(args.plot, "--plot") if args.plot is not None else None
    with _progress(args, args.samples, "sample") as bar:
        report, values = robust(inp, args.samples, args.seed, bar)
    if plot_dir is not None:
        from .plots import robust_figures, save

        hist, tor = robust_figures(report, values)
        report["plots"] = [str(save(hist, plot_dir / f"histograms.{args.format}")),
                           str(save(tor, plot_dir / f"tornado.{args.format}"))]
    print(dumps(report) if args.json else robust_summary(report))
    return 0


def _pareto(args) -> int:
    from .files.requirements_file import load_requirements
    from .pareto import front, parse_objectives
    from .report import pareto_summary

    req = load_requirements(args.file)
    names = parse_objectives(args.objectives)
    if not 2 <= args.points <= 101:
        raise InputError("--points", args.points, "must be a whole number from 2 to 101", "e.g. --points 11")
    plot_dir = out_dir(args.plot, "--plot") if args.plot is not None else None
    with _progress(args, args.points ** (len(names) - 1), "point") as bar:
        res = front(req, names, args.points, bar)
    if not res["success"]:
        if args.json:
            print(dumps(res))
        print(f"synth: infeasible: {res['message']}", file=sys.stderr)
        return 1
    free = req.free_names()
    if plot_dir is not None:
        from .plots import pareto_figure, save

        res["plot"] = str(save(pareto_figure(res, free), plot_dir / f"pareto.{args.format}"))
    print(dumps(res) if args.json else pareto_summary(res, free))
    return 0


def _output_args(p, plot_help: str) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object in SI units")
    p.add_argument("--plot", metavar="DIR", help=plot_help)
    p.add_argument("--format", choices=FORMATS, default="png", help="of the plots (default png)")


def _seed(text: str) -> int:
    """--seed: a whole number numpy and scipy accept as a seed."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid int value: {text!r}") from None
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"{value} is not a whole number from 0 to {2**32 - 1}; e.g. --seed 1")
    return value


def _sim_args(p) -> None:
    p.add_argument("--fates", type=int, default=0, metavar="N",
                   help="also simulate N starts of the grasp-state plane and compare their fates")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the fate starts (default 0)")


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    ap = argparse.ArgumentParser(prog="synth", description="Design and analyse 2-phalanx underactuated fingers.")
    ap.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    a = sub.add_parser("analyze", help="everything the paper can say about one finger file")
    a.add_argument("file", help="finger file (TOML), see README")
    _output_args(a, "draw the finger at each contact, its grasp-state plane, and f1, f2 against theta2 into DIR")
    a.add_argument("--report", metavar="FILE.pdf", help="a one-page PDF report: drawing, forces, grasp-state "
                   "plane and the key numbers")
    a.set_defaults(run=_analyze)
    t = sub.add_parser("atlas", help="sweep one or two parameters of a finger file and map a metric")
    t.add_argument("file", help="finger file (TOML), as for analyze")
    t.add_argument("--vary", action="append", required=True, metavar="NAME=LOW:HIGH:N",
                   help="parameter to sweep, e.g. r2/r1=0.05:0.95:91 (give once or twice)")
    t.add_argument("--metric", default="mu_star", help="mu_star, closing_ejection_free, kappa_max, kappa_min, "
                   "kappa_mean, negative_force_fraction, isotropy_error, f1, f2 (the last three at the first contact)")
    t.add_argument("--out", required=True, metavar="DIR", help="writes atlas.npz, atlas.csv and atlas.png")
    t.add_argument("--resolution", type=int, default=None, help="mu* on the grid at N k2 cells (default: the circle quadrature, within 1e-4)")
    t.add_argument("--scheduler", metavar="ADDRESS", help="run on a dask.distributed cluster (pip install dask[distributed])")
    t.add_argument("--json", action="store_true", help="print a JSON summary; no progress bar")
    t.add_argument("--format", choices=FORMATS, default="png", help="of the plot (default png)")
    t.set_defaults(run=_atlas)
    d = sub.add_parser("design", help="requirements file -> a verified finger design (the main job)")
    d.add_argument("file", help="requirements file (TOML), see README")
    d.add_argument("--json", action="store_true", help="print one JSON object in SI units")
    d.add_argument("--out", metavar="DIR", help="write DIR/design.json and DIR/design.toml (for synth analyze)")
    d.add_argument("--simulate", action="store_true", help="check the design in MuJoCo (pip install -e '.[sim]')")
    _sim_args(d)
    d.set_defaults(run=_design)
    e = sub.add_parser("export", help="a finger file as a MuJoCo model (mjcf) or a dimensioned drawing (svg, dxf)")
    e.add_argument("file", help="finger file (TOML), e.g. the design.toml of synth design --out")
    e.add_argument("--format", required=True, choices=("mjcf", "svg", "dxf"))
    e.add_argument("--out", required=True, metavar="PATH", help="file to write")
    e.add_argument("--theta2", metavar="ANGLE", help='drawings: the distal angle, e.g. "30 deg" (default: the '
                   "first contact's)")
    e.set_defaults(run=_export)
    r = sub.add_parser("robust", help="a finger file's [tolerances]: Monte Carlo, worst case and sensitivities")
    r.add_argument("file", help="finger file (TOML) with a [tolerances] table")
    r.add_argument("--samples", type=int, default=2000, help="Monte Carlo samples (scrambled Sobol; default 2000)")
    r.add_argument("--seed", type=_seed, default=12345, help="seed of the Sobol scrambling (default 12345)")
    _output_args(r, "histograms and a tornado chart of the sensitivities into DIR")
    r.set_defaults(run=_robust)
    q = sub.add_parser("pareto", help="requirements file -> the verified trade-off front of two or three objectives")
    q.add_argument("file", help="requirements file (TOML); its [objective] is replaced by --objectives")
    q.add_argument("--objectives", required=True, metavar="A,B[,C]", help="two or three of isotropy_error, mu_star, "
                   "min_force, max_force, length (the first is optimised, the others bounded by epsilon)")
    q.add_argument("--points", type=int, default=11, help="epsilon values per bounded objective (default 11)")
    _output_args(q, "the front with the knee and a table of the designs into DIR")
    q.set_defaults(run=_pareto)
    m = sub.add_parser("simulate", help="check a finger file in MuJoCo: forces at its contacts, fates of W")
    m.add_argument("file", help="finger file (TOML)")
    m.add_argument("--json", action="store_true", help="print one JSON object in SI units")
    m.add_argument("--grasp", action="store_true", help="close the open finger on each [[objects]] cylinder and "
                   "compare where it rests with the closed form and eq. (2)")
    m.add_argument("--video", metavar="PATH", help="a GIF (or .mp4) of the finger closing on the first cylinder "
                   "(needs an offscreen renderer: MUJOCO_GL=egl or osmesa)")
    _sim_args(m)
    m.set_defaults(run=_simulate)
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    try:
        return args.run(args)
    except InputError as e:
        print(f"synth: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("synth: interrupted", file=sys.stderr)
        return 130
    except RecursionError:
        print("synth: error: the input nests too deeply to process", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `synth analyze FILE | head`: the reader has gone, so stop quietly
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as e:  # a bug, not the user's input: one line, and a code the tests refuse
        print(f"synth: internal error: {type(e).__name__}: {str(e)[:300]} (please report it with the input file)",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
