"""`synth` command line. Exit codes: 0 result, 1 infeasible or unmet requirement (or a simulation that
disagrees with the analysis), 2 bad input, 130 interrupted."""
from __future__ import annotations

import argparse
import contextlib
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

from ..files.output import atomic, dumps, out_dir, out_file, write_text
from ..model.errors import CapReached, InputError


def _analyze(args) -> int:
    from ..exports.report import report_title, summary
    from .api import analysis_plots, analyze, load_finger, report_pdf

    inp = load_finger(args.file)
    plot_dir = out_dir(args.plot, "--plot") if args.plot is not None else None
    if args.report is not None:
        _report_path(args.report)
    a = analyze(inp)
    report = a.to_dict()
    if plot_dir is not None:
        report["plots"] = [str(p) for p in analysis_plots(inp, plot_dir, args.format)]
    if args.report is not None:
        report["report"] = str(report_pdf(inp, args.report, report_title(args.file, inp.name)))
    print(dumps(report) if args.json else summary(a))
    return 0


def _report_path(path: str) -> None:
    """InputError unless ``path`` (--report) is a .pdf file that can be written."""
    if not path.lower().endswith(".pdf"):
        raise InputError("--report", path, "must be a .pdf file", "e.g. --report report.pdf")
    out_file(path, "--report")


def _design(args) -> int:
    from ..exports.report import outcome_summary, report_title
    from ..model.finger import Cylinder
    from .api import analysis_plots, design, load_requirements, report_pdf

    req = load_requirements(args.file)
    d = out_dir(args.out, "--out") if args.out is not None else None
    plot_dir = out_dir(args.plot, "--plot") if args.plot is not None else None
    if args.report is not None:
        _report_path(args.report)
    result = design(req, executor=_dask_executor(args.scheduler) if args.scheduler else None)
    res = result.to_dict()
    if result.design is not None:
        if plot_dir is not None:
            res["plots"] = [str(p) for p in analysis_plots(result, plot_dir, args.format,
                                                           (req.force_min, req.force_max))]
        if args.report is not None:
            res["report"] = str(report_pdf(result, args.report, report_title(
                args.file, req.name, "the design found" if result.success else "no design; the closest one")))
    bad, sim = [], None
    if args.simulate and result.design is not None:
        f = result.finger_file()
        args.grasp = bool(f.objects)
        sim = _simulation(f.design, f.contacts, args, f.objects, f.palm)
        names = [f"targets[{i}]" for i, t in enumerate(req.targets) if isinstance(t, Cylinder)]
        res["simulation"], bad = sim.to_dict(), list(sim.failures()) + list(sim.unheld(names))
        res["simulation"]["unheld"] = list(sim.unheld(names))
    if d is not None:
        write_text(d / "design.json", dumps(res))
        if result.success:
            write_text(d / "design.toml", result.toml())
        else:  # no finger file for a design that does not meet the requirements; none left from before
            (d / "design.toml").unlink(missing_ok=True)
    print(dumps(res) if args.json else outcome_summary(result, sim))
    if not result.success:
        print(f"synth: infeasible: {result.message}", file=sys.stderr)
        return 1
    for m in bad:
        print(f"synth: simulation contradicts the design: {m}", file=sys.stderr)
    return 1 if bad else 0


def _export(args) -> int:
    from ..exports.drawing import drawn_pose
    from ..model import units
    from .api import export, load_finger

    f = load_finger(args.file)
    th = units.parse(args.theta2, "angle", "--theta2") if args.theta2 is not None else None
    t0 = time.perf_counter()

    def say(text: str) -> None:
        print(f"synth: {time.perf_counter() - t0:5.1f} s  {text}", file=sys.stderr, flush=True)

    path = export(f, args.out, th, args.format, source=Path(args.file).name, pose=args.pose, meshes=args.meshes,
                  parts=args.parts, progress=say)
    if args.format in ("svg", "dxf", "pdf") and not args.parts:
        shown = [f"theta{j} = {math.degrees(t):.4g} deg" for j, t in enumerate(drawn_pose(f.design, f.contacts, th)[1:], 2)]
        print(f"drawing at {', '.join(shown)}", file=sys.stderr)
    done = f" in {time.perf_counter() - t0:.1f} s" if args.format in ("step", "stl") else ""
    print(f"wrote {path}{done}", file=sys.stderr)
    return 0


@contextlib.contextmanager
def _progress(args, total: int | None, unit: str):
    """A progress bar on a terminal's stderr (not with --json): yields update(done, total), or None.
    ``total`` None: known at the first update."""
    if total == 0 or args.json or not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=total, unit=unit, file=sys.stderr)

    def update(i, n):
        if bar.total != n:
            bar.total = n
        bar.update(i - bar.n)

    try:
        yield update
    finally:
        bar.close()


def _simulation(design, contacts, args, objects=(), palm=None, meshes=None):
    """Run the MuJoCo checks (forces, fates, grasps); print progress for fates on a terminal; the video. ``meshes``:
    an STL export's directory whose solids the model carries."""
    from ..exports.parts import read_meshes
    from ..sim.mujoco import check_renderer, simulate, video

    ms = read_meshes(meshes, design) if meshes is not None else None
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
        rep, runs = simulate(design, contacts, args.fates, args.seed, bar, objects, palm, grasp, meshes=ms)
    if want_video:
        rep = replace(rep, video=str(atomic(want_video, lambda tmp: video(design, runs[0], tmp))))
    return rep


def _simulate(args) -> int:
    from ..exports.report import simulation_summary
    from .api import load_finger

    f = load_finger(args.file)
    n = f.design.n
    if args.grasp and not f.objects:  # each format's table of cylinders
        if n == 2:
            raise InputError("--grasp", args.file, "has no [[objects]] to close on",
                             "add a cylinder: [[objects]] diameter = ..., center = [x, y]")
        raise InputError("--grasp", True, "needs a cylinder to close on: the file has no [[contacts]] with diameter "
                         "and center", 'add one, e.g. diameter = "40 mm", center = ["28 mm", "20 mm"]')
    if n > 2 and not f.contacts and not args.fates:
        raise InputError("contacts", None, "the file has no [[contacts]] to check", "add k = [...] and theta = [...]")
    rep = _simulation(f.design, f.contacts, args, f.objects, f.palm, meshes=args.meshes)
    bad = rep.failures()
    print(dumps(rep.to_dict()) if args.json else simulation_summary(rep))
    for m in bad:
        print(f"synth: simulation disagrees: {m}", file=sys.stderr)
    return 1 if bad else 0


FORMATS = ("png", "svg", "pdf")  # as synth.plots.figures.FORMATS, without importing matplotlib at start-up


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


def _atlas(args) -> int:
    from ..files.output import write_atlas
    from ..plots.figures import contour_figure, line_figure, save
    from ..synthesis.atlas import atlas_axes
    from .api import atlas, load_finger

    inp = load_finger(args.file)
    atlas_axes(args.vary, args.resolution, inp.design)  # bad input is refused before the output directory is made
    out = out_dir(args.out, "--out")
    executor = _dask_executor(args.scheduler) if args.scheduler else None
    with _progress(args, None, "design") as bar:  # the total comes with the first update
        res = atlas(inp, args.vary, args.metric, args.resolution, executor, bar)
    grid, csv = write_atlas(out, res)
    mark, kinds = res.current, res.kinds
    title = Path(args.file).name
    if res.y is not None:
        fig = contour_figure(res.x, res.y, res.values, res.names[0], res.names[1], title,
                             mark=mark if all(math.isfinite(m) for m in mark) else None, metric=res.metric,
                             xkind=kinds[0], ykind=kinds[1])
    else:
        fig = line_figure(res.x, res.values[0], res.names[0], res.metric, title,
                          mark=mark[0] if math.isfinite(mark[0]) else None, xkind=kinds[0])
    plot = save(fig, out / f"atlas.{args.format}")
    summary = res.to_dict() | {"grid": str(grid), "csv": str(csv), "plot": str(plot)}
    if args.json:
        print(dumps(summary))
    else:
        unit = f" {res.unit}" if res.unit else ""
        axes_values = [res.x] + ([res.y] if res.y is not None else [])
        span = "no point" if summary["min"] is None else f"{summary['min']:.4g}{unit} .. {summary['max']:.4g}{unit}"
        print(f"{res.metric} over {' x '.join(f'{n} ({len(v)})' for n, v in zip(res.names, axes_values))}: "
              f"{span} in {res.wall_time_s:.1f} s; {res.invalid_points} points could not be built")
        print(f"wrote {summary['grid']}, {summary['csv']}, {summary['plot']}")
    return 0


def _robust(args) -> int:
    from ..exports.report import robust_summary
    from .api import load_finger, robust

    f = load_finger(args.file)
    if f.design.n > 2 and args.scheduler:
        raise InputError("--scheduler", args.scheduler, f"computes mu* batches, and mu* is not defined for "
                         f"{f.design.n} phalanges", "drop it: the samples of n phalanges are fast (no mu*)")
    plot_dir = out_dir(args.plot, "--plot") if args.plot is not None else None
    executor = _dask_executor(args.scheduler) if args.scheduler else None
    with _progress(args, args.samples, "sample") as bar:
        res = robust(f, args.samples, args.seed, bar, executor)
    report = res.to_dict()
    if plot_dir is not None:
        from ..plots.figures import robust_figures, save

        hist, tor = robust_figures(res)
        report["plots"] = [str(save(hist, plot_dir / f"histograms.{args.format}")),
                           str(save(tor, plot_dir / f"tornado.{args.format}"))]
    print(dumps(report) if args.json else robust_summary(res))
    return 0


def _pareto(args) -> int:
    from ..exports.report import pareto_summary
    from ..synthesis.requirements import Requirements
    from .api import load, not_requirements, pareto

    req = load(args.file)
    if not isinstance(req, Requirements):  # a finger file: say which commands take it
        raise not_requirements(args.file, req, "pareto")
    plot_dir = out_dir(args.plot, "--plot") if args.plot is not None else None
    n = len([o for o in args.objectives.split(",") if o.strip()])
    with _progress(args, args.points ** max(n - 1, 1), "point") as bar:
        res = pareto(req, args.objectives, args.points, bar)
    js = res.to_dict()
    if not res.success:
        if args.json:
            print(dumps(js))
        print(f"synth: infeasible: {res.message}", file=sys.stderr)
        return 1
    free = req.free_names()
    if plot_dir is not None:
        from ..plots.figures import pareto_figure, save

        js["plot"] = str(save(pareto_figure(res, free), plot_dir / f"pareto.{args.format}"))
    print(dumps(js) if args.json else pareto_summary(res, free))
    return 0


def _serve(args) -> int:
    import ipaddress
    import socket

    try:
        import uvicorn

        from .serve.app import LOOPBACK, Limits, create_app
    except ImportError as e:
        raise InputError("serve", e.name, "is not installed", "pip install -e '.[serve]'") from None
    if not 0 <= args.port <= 65535:
        raise InputError("--port", args.port, "is not a port", "give 1 to 65535, e.g. --port 8050")
    try:
        loopback = ipaddress.ip_address(socket.gethostbyname(args.host)).is_loopback
    except (OSError, ValueError):
        raise InputError("--host", args.host, "is not an address of this machine", "e.g. --host 127.0.0.1") from None
    if args.file is not None:
        from .api import load

        load(args.file)  # a bad file is refused here, with its message
    hosts = list(LOOPBACK) + [args.host]
    token = None
    if not loopback:  # beyond this machine: a token, as Jupyter has; the names this machine answers to
        import secrets

        token = secrets.token_urlsafe(24)
        if args.host in ("0.0.0.0", "::"):
            name = socket.gethostname()
            hosts += [name, socket.getfqdn()]
            with contextlib.suppress(OSError):
                hosts += socket.gethostbyname_ex(name)[2]
    limits = Limits()
    app = create_app(args.file, limits, hosts, token)
    if not loopback:
        print(f"synth: warning: listening on {args.host}: anyone who can reach it and has the token can use the "
              "studio (and its CPU); keep the URL below to yourself", file=sys.stderr)
    sock = socket.socket(socket.AF_INET6 if ":" in args.host else socket.AF_INET)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((args.host, args.port))
    except OSError as e:
        raise InputError("--port", args.port, f"cannot be used ({e.strerror})", "choose another, e.g. --port 8051") from None
    sock.listen(128)  # connections wait from now on, while the workers start
    host, port = sock.getsockname()[:2]
    shown = {"0.0.0.0": "127.0.0.1", "::": "::1"}.get(host, host)  # listening everywhere: this machine's address
    query = f"?token={token}" if token else ""
    print(f"synth studio: open http://{'[' + shown + ']' if ':' in shown else shown}:{port}/{query}  (Ctrl-C stops "
          "it)", flush=True)

    class Server(uvicorn.Server):
        def handle_exit(self, sig, frame):  # Ctrl-C: end the syntheses first, so that their waiters get a 503
            app.state.studio.jobs.shutdown()
            super().handle_exit(sig, frame)

    Server(uvicorn.Config(app, log_level="warning", timeout_graceful_shutdown=2, limit_concurrency=limits.connections,
                          timeout_keep_alive=5)).run(sockets=[sock])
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
    from ..version import __version__

    ap = argparse.ArgumentParser(prog="synth", description="Design and analyse 2-phalanx underactuated fingers.")
    ap.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    a = sub.add_parser("analyze", help="everything the paper can say about one finger file")
    a.add_argument("file", help="finger file (TOML), see the docs: File formats")
    _output_args(a, "draw the finger at each contact, its grasp-state plane, and f1, f2 against theta2 into DIR")
    a.add_argument("--report", metavar="FILE.pdf", help="a design-review PDF (A4, a few pages): the key numbers and "
                   "checks, the finger at each contact, the forces and the grasp-state plane")
    a.set_defaults(run=_analyze)
    t = sub.add_parser("atlas", help="sweep one or two parameters of a finger file and map a metric")
    t.add_argument("file", help="finger file (TOML), as for analyze")
    t.add_argument("--vary", action="append", required=True, metavar="NAME=LOW:HIGH:N",
                   help="parameter to sweep, e.g. r2/r1=0.05:0.95:91 (give once or twice)")
    t.add_argument("--metric", default="mu_star", help="mu_star, closing_ejection_free, kappa_max, kappa_min, "
                   "kappa_mean, negative_force_fraction, isotropy_error, closing_margin, drive_margin, f1, f2 "
                   "(isotropy_error, closing_margin and the forces at the first contact)")
    t.add_argument("--out", required=True, metavar="DIR", help="writes atlas.npz, atlas.csv and atlas.png")
    t.add_argument("--resolution", type=int, default=None, help="mu* on the grid at N k2 cells (default: the circle quadrature, within 1e-4)")
    t.add_argument("--scheduler", metavar="ADDRESS", help="run on a dask.distributed cluster (pip install dask[distributed])")
    t.add_argument("--json", action="store_true", help="print a JSON summary; no progress bar")
    t.add_argument("--format", choices=FORMATS, default="png", help="of the plot (default png)")
    t.set_defaults(run=_atlas)
    d = sub.add_parser("design", help="requirements file -> a verified finger design (the main job)")
    d.add_argument("file", help="requirements file (TOML), see the docs: File formats")
    d.add_argument("--json", action="store_true", help="print one JSON object in SI units")
    d.add_argument("--out", metavar="DIR", help="write DIR/design.json and DIR/design.toml (for synth analyze)")
    d.add_argument("--simulate", action="store_true", help="check the design in MuJoCo (pip install -e '.[sim]')")
    d.add_argument("--report", metavar="FILE.pdf", help="a design-review PDF of the design found (or the closest one): its requirements "
                   "met or not, key numbers, the finger at every target, forces and the grasp-state plane")
    d.add_argument("--plot", metavar="DIR", help="the figures of synth analyze --plot for the design found, into DIR")
    d.add_argument("--format", choices=FORMATS, default="png", help="of the plots (default png)")
    d.add_argument("--scheduler", metavar="ADDRESS", help="enumerate a tendon catalogue on a dask.distributed cluster, "
                   "at any number of choices (pip install dask[distributed])")
    _sim_args(d)
    d.set_defaults(run=_design)
    e = sub.add_parser("export", help="a finger file as a MuJoCo model (mjcf), a dimensioned drawing (svg, dxf, pdf), "
                       "a STEP assembly (step) or printable STL parts with a bill of materials (stl)")
    e.add_argument("file", help="finger file (TOML), e.g. the design.toml of synth design --out")
    e.add_argument("--format", required=True, choices=("mjcf", "svg", "dxf", "pdf", "step", "stl"))
    e.add_argument("--out", required=True, metavar="PATH", help="file to write (a directory for stl and --parts)")
    e.add_argument("--theta2", metavar="ANGLE", help='drawings: the distal angle, e.g. "30 deg" (default: the '
                   "first contact's)")
    e.add_argument("--pose", metavar="POSE", help='step: "open", "contact" or "contact N" (default: the first '
                   "contact, else open)")
    e.add_argument("--meshes", metavar="DIR", help="mjcf: carry the solids of an stl export in DIR (mesh geoms, "
                   "masses and inertias)")
    e.add_argument("--parts", action="store_true", help="svg, dxf, pdf: a drawing of every printed part into the "
                   "directory --out")
    e.set_defaults(run=_export)
    r = sub.add_parser("robust", help="a finger file's [tolerances]: Monte Carlo, worst case and sensitivities")
    r.add_argument("file", help="finger file (TOML) with a [tolerances] table")
    r.add_argument("--samples", type=int, default=2000, help="Monte Carlo samples (scrambled Sobol; default 2000)")
    r.add_argument("--scheduler", metavar="ADDRESS", help="compute the samples' mu* on a dask.distributed cluster "
                   "(pip install dask[distributed]); the results are the same")
    r.add_argument("--seed", type=_seed, default=12345, help="seed of the Sobol scrambling (default 12345)")
    _output_args(r, "histograms and a tornado chart of the sensitivities into DIR")
    r.set_defaults(run=_robust)
    q = sub.add_parser("pareto", help="requirements file -> the verified trade-off front of two or three objectives")
    q.add_argument("file", help="requirements file (TOML); its [objective] is replaced by --objectives")
    q.add_argument("--objectives", required=True, metavar="A,B[,C]", help="two or three of isotropy_error, mu_star, "
                   "min_force, max_force, length, closing_margin (the first is optimised, the others bounded by "
                   "epsilon)")
    q.add_argument("--points", type=int, default=11, help="epsilon values per bounded objective (default 11)")
    _output_args(q, "the front with the knee and a table of the designs into DIR")
    q.set_defaults(run=_pareto)
    v = sub.add_parser("serve", help="the design studio in the browser (needs the serve extra)")
    v.add_argument("file", nargs="?", help="a finger or requirements file to open on (default: an example)")
    v.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    v.add_argument("--port", type=int, default=8050, help="port (default 8050; 0: any free port)")
    v.set_defaults(run=_serve)
    m = sub.add_parser("simulate", help="check a finger file in MuJoCo: forces at its contacts, fates of W")
    m.add_argument("file", help="finger file (TOML)")
    m.add_argument("--json", action="store_true", help="print one JSON object in SI units")
    m.add_argument("--grasp", action="store_true", help="close the open finger on each [[objects]] cylinder and "
                   "compare where it rests with the closed form and eq. (2)")
    m.add_argument("--video", metavar="PATH", help="a GIF (or .mp4) of the finger closing on the first cylinder "
                   "(needs an offscreen renderer: MUJOCO_GL=egl or osmesa)")
    m.add_argument("--meshes", metavar="DIR", help="simulate the model that carries the solids of an stl export in "
                   "DIR (their masses and inertias)")
    _sim_args(m)
    m.set_defaults(run=_simulate)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the `synth` command line; returns the exit code (0, 1, 2, 3 or 130)."""
    ap = _parser()
    args = ap.parse_args(argv)
    try:
        return args.run(args)
    except InputError as e:
        opt = "--" + e.field.replace("_", "-")  # a keyword of the library call is an option here
        msg = str(e)
        if e.field in vars(args) and any(a.startswith(opt) for a in (argv if argv is not None else sys.argv)):
            msg = opt + msg[len(e.field):]
        print(f"synth: error: {msg}", file=sys.stderr)
        return 2
    except CapReached as e:  # a valid request over a cost cap (synth.model.limits), refused before its work
        print(f"synth: cap reached: {e}", file=sys.stderr)
        return 1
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
