"""The studio's HTTP API and page (Starlette). Every number comes from the public API (:mod:`synth.app.api`):
this module reads requests, bounds their work and writes JSON in SI units.

Routes:

- ``GET /`` the page; ``GET /static/...`` its files, from one fixed directory of the package;
- ``POST /api/analyze`` ``{"toml"}`` → the JSON of ``synth analyze --json``;
- ``POST /api/design`` ``{"toml"}`` → the JSON of ``synth design --json`` (waits for the result);
- ``POST /api/export`` ``{"toml", "format"}`` → the file (``toml``, ``mjcf``, ``svg``, ``dxf`` or ``pdf``);
- ``POST /api/view`` ``{"toml", "set", "theta2_limits", "contact"}`` → the studio's live view of a finger of 2 or
  n phalanges (``set``: parameters by the names of :func:`synth.model.parameters.parameters`; ``theta2_limits``: 2
  phalanges; a view of n phalanges says so with ``"phalanges": n``);
- ``POST /api/requirements`` ``{"toml"}`` → a requirements file (or a finger's default one) of 2 or n phalanges as
  form fields;
- ``POST /api/jobs`` ``{"toml"}`` → a synthesis job, ``GET /api/jobs/{id}`` its progress and result,
  ``DELETE /api/jobs/{id}`` stops it (``?wait=S``: answer when it ends, or after S ≤ 30 s);
- ``GET /api/start`` the file the server was started on.

Bad input is a 4xx with ``{"error": "<the CLI's message>"}``; work over its time limit a 503.
"""
from __future__ import annotations

import asyncio
import difflib
import json
import math
import multiprocessing
import secrets
import signal
import tempfile
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import anyio
import numpy as np
from starlette.applications import Starlette
from starlette.requests import ClientDisconnect, Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from ...analysis.analysis import held_phalanges
from ...files import catalogues
from ...files.output import finite
from ...model.errors import InputError
from ...model.finger import Contact, Cylinder
from ...model.parameters import PARAMETERS, parameters
from ...model.units import DISPLAY
from ...synthesis.requirements import Fixed, Free, FromCatalogue, Requirements, Tie
from .. import api

STATIC = Path(__file__).parent / "static"
EXAMPLE = "example_finger.toml"  # the page opens on it when no file is given
EXPORTS = {"toml": ("design.toml", "application/toml"), "mjcf": ("finger.xml", "application/xml"),
           "svg": ("finger.svg", "image/svg+xml"), "dxf": ("finger.dxf", "application/dxf"),
           "pdf": ("report.pdf", "application/pdf")}
FATE_CODES = "0123456789"


@dataclass(frozen=True)
class Limits:
    """What one request may cost. Requests over a cap are refused (4xx) before any work."""

    body_bytes: int = 1 << 20  #: request body [bytes]
    analyze_s: float = 20.0  #: time limit of an analysis or export [s]
    design_s: float = 600.0  #: time limit of a synthesis [s]
    analyses: int = 4  #: analyses at once (threads)
    designs: int = 2  #: syntheses at once (processes; the rest wait)
    queued: int = 8  #: syntheses waiting or running; beyond, 503
    kappa_points: int = 121  #: [kappa_box] points per axis
    resolution: int = 400  #: [mu_star] resolution
    kept_jobs: int = 64  #: finished jobs remembered for GET /api/jobs/{id}


class Refused(Exception):
    """A request the server answers with ``status`` and ``{"error": message}``."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def _json(obj, status: int = 200) -> Response:
    return Response(json.dumps(finite(obj), allow_nan=False), status_code=status, media_type="application/json")


JSON_TYPES = {dict: "an object", list: "an array", str: "a string", int: "a number", float: "a number", bool: "a boolean",
              type(None): "null"}


def _keys(body: dict, allowed: tuple[str, ...]) -> dict:
    """``body`` if it has no key outside ``allowed``, as a file's tables have none outside theirs."""
    for k in body:
        if k not in allowed:
            near = difflib.get_close_matches(str(k), allowed, n=1)
            raise InputError(str(k), body[k], "is not a key of this request",
                             f"did you mean {near[0]!r}?" if near else "use " + ", ".join(allowed))
    return body


async def _body(request: Request, limits: Limits, allowed: tuple[str, ...] = ("toml",)) -> dict:
    """The JSON object of a request body, read at most ``limits.body_bytes``, with keys from ``allowed`` only."""
    size = request.headers.get("content-length")
    if size is not None and (not size.isdigit() or int(size) > limits.body_bytes):
        raise Refused(413, f"the request body is larger than {limits.body_bytes // 1024} KiB; send the file's text "
                           "alone (no file needs that much)")
    chunks, n = [], 0
    async for chunk in request.stream():
        n += len(chunk)
        if n > limits.body_bytes:
            raise Refused(413, f"the request body is larger than {limits.body_bytes // 1024} KiB")
        chunks.append(chunk)
    try:
        obj = json.loads(b"".join(chunks).decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise Refused(400, 'the request body is not JSON; send {"toml": "<the file\'s text>"}') from None
    if not isinstance(obj, dict):
        raise Refused(400, 'the request body must be a JSON object, e.g. {"toml": "<the file\'s text>"}')
    return _keys(obj, allowed)


def _load(body: dict, limits: Limits, kind: type | None = None):
    """The finger file or requirements of ``body["toml"]``, within the caps."""
    if "toml" not in body:
        raise InputError("toml", None, "is missing", 'send {"toml": "<the text of a finger or requirements file>"}')
    text = body["toml"]
    if not isinstance(text, str):
        raise InputError("toml", JSON_TYPES.get(type(text), "a value"), "must be a string: the text of the file",
                         'send {"toml": "<the text of a finger or requirements file>"}')
    f = api.loads(text, "the toml text")
    if kind is api.FingerFile and isinstance(f, Requirements):
        raise InputError("toml", "a requirements file", "is not a finger file",
                         "design it first (POST /api/design); analyze and export take the design's finger file")
    if kind is Requirements and not isinstance(f, Requirements):
        raise InputError("toml", "a finger file", "is not a requirements file",
                         "send a file with [parameters] and [[targets]]")
    if isinstance(f, api.FingerFile):
        if f.box is not None and f.box.n > limits.kappa_points:
            raise InputError("kappa_box.points", f.box.n, f"is more than the studio computes ({limits.kappa_points})",
                             "use fewer points here, or synth analyze on the command line")
        if f.resolution > limits.resolution:
            raise InputError("mu_star.resolution", f.resolution,
                             f"is more than the studio computes ({limits.resolution})",
                             "use a lower resolution here, or synth analyze on the command line")
    return f


# -- the live view --------------------------------------------------------------------------------
STAGE_PARTS = {"a": "crank a", "b": "coupler b", "c": "output link c", "psi": "output angle ψ"}


def _what(p) -> tuple[str, str]:
    """(group, what it is) of an n-phalanx parameter, for the page: e.g. ("phalanges", "phalanx 2")."""
    kind, *at = p.slot
    if kind == "lengths":
        return "phalanges", f"phalanx {at[0] + 1}"
    if kind == "radii":
        return "pulleys", f"pulley at joint {at[0] + 1}"
    if kind == "stage":
        return f"four-bar driving joint {at[0] + 2}", STAGE_PARTS[at[1]]
    if kind in ("stiffness", "neutral"):
        return "springs", f"{'stiffness' if kind == 'stiffness' else 'neutral angle'} at joint {at[0] + 2}"
    if kind in ("base_stiffness", "base_neutral"):
        return "springs", f"{'stiffness' if kind == 'base_stiffness' else 'neutral angle'} at joint 1 (palm)"
    return "actuation", "torque Ta at joint 1"


def _slider(p, d) -> dict:
    """One design parameter of design ``d`` as a slider: name, unit, value and range in display units (angles over
    ±180°, a stiffness from 0 to 4 times its value or 100, anything else from a quarter to 4 times its value)."""
    unit, k = DISPLAY[p.kind]
    v = p.get(d) * k
    if p.kind == "angle":
        lo, hi = -180.0, 180.0
    elif p.kind == "stiffness":
        lo, hi = 0.0, max(4 * v, 100.0)
    else:
        lo, hi = v / 4, 4 * v
    return {"name": p.name, "kind": p.kind, "unit": unit, "factor": k, "value": v, "min": lo, "max": hi}


def _parameters(f) -> list[dict]:
    """Each design parameter of the finger file as a slider (:func:`_slider`): the paper's names for 2 phalanges, the
    names of :func:`synth.model.parameters.parameters` for n, each with its group and what it is."""
    d = f.design
    if d.n > 2:
        return [_slider(p, d) | dict(zip(("group", "what"), _what(p)))
                for p in parameters(d.n, d.transmission.kind)]
    return [_slider(p, d) for p in PARAMETERS if p.file_key and p.applies_to(d.transmission.kind)]


def _plane(st) -> dict:
    """The grasp-state plane behind μ* (a :class:`synth.analysis.analysis.Stability`'s) for drawing: fates as
    digits, row by θ2 (the pair's θ2, θ_n, for the distal pair of n phalanges), and the equilibrium curve."""
    p, l2 = st.plane, st.design.l2
    step = max(1, len(p.theta2) // 240)  # at most 240 rows on screen
    fate = p.fate[::step]
    eq = np.column_stack([np.degrees(p.equilibrium_theta2), p.equilibrium_k2 / l2])[:: max(1, len(p.equilibrium_k2) // 400)]
    return {"theta2_deg": [float(np.degrees(p.theta2[0])), float(np.degrees(p.theta2[-1]))],
            "rows": int(fate.shape[0]), "cols": int(fate.shape[1]),
            "fate": "".join("".join(FATE_CODES[int(x)] for x in row) for row in fate),
            "equilibrium": eq.tolist()}


def _deg_pair(lim):
    """Joint limits (lo, hi) [rad] as [lo, hi] [deg], or None."""
    return None if lim is None else [math.degrees(lim[0]), math.degrees(lim[1])]


def view(body: dict, limits: Limits) -> dict:
    """The studio's view of a finger with the requested changes: its text, sliders, drawing, curves and analysis."""
    f = _load(body, limits, api.FingerFile)
    values = body.get("set") or {}
    if not isinstance(values, dict):
        raise InputError("set", values, "must map parameter names to SI values", 'e.g. {"distal_pulley_radius": 0.004}')
    if "theta2_limits" in body:
        lim = body["theta2_limits"]
        if not (lim is None or isinstance(lim, list) and len(lim) == 2
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in lim)):
            raise InputError("theta2_limits", lim, "must be [min, max] in rad, or null for the full circle",
                             "e.g. [0, 1.745]")
        f = api.with_parameters(f, values, None if lim is None else tuple(lim))
    elif values:
        f = api.with_parameters(f, values)
    i = body.get("contact", 0)
    n = len(f.contacts)
    if n and (isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < n):
        raise InputError("contact", i, f"is not the index of a contact situation (the file has {n})",
                         f"give 0 to {n - 1}")
    a = api.analyze(f)
    if f.design.n > 2:
        return _indexed_view(f, a, i if n else None)
    th, f1, f2 = api.forces_vs_theta2(f, i if n else 0)
    cyl = [f.object_at(c) for c in f.contacts]
    return {
        "toml": api.to_toml(f),
        "transmission": f.design.transmission.kind,
        "parameters": _parameters(f),
        "theta2_limits": None if not f.design.finger.limited else
        [math.degrees(f.design.finger.theta2_min), math.degrees(f.design.finger.theta2_max)],
        "contacts": [{"k1": c.k1, "k2": c.k2, "theta2": c.theta2,
                      "cylinder": None if o is None else o[0].diameter} for c, o in zip(f.contacts, cyl)],
        "contact": i if n else None,
        "sketch": api.sketch(f, i if n else None).svg(),
        "curves": {"theta2_deg": np.degrees(th).tolist(), "f1": f1.tolist(), "f2": f2.tolist()},
        "plane": _plane(a.stability),
        "analysis": a.to_dict(),
    }


def _indexed_view(f, a, i: int | None) -> dict:
    """:func:`view` of an n-phalanx finger at contact ``i`` (None: the file has none): every phalanx force against
    the distal joint's angle, the distal pair's grasp-state plane where it is defined (else why not)."""
    d = f.design
    th, F = api.forces_along(f, i or 0)
    st = a.stability
    plane = None
    if st is not None:
        plane = _plane(st) | {"of": "distal pair", "joint": d.n, "phalanges": [d.n - 1, d.n],
                              "held": held_phalanges(d.n), "span_deg": [math.degrees(x) for x in st.design.finger.span()]}
    return {
        "toml": api.to_toml(f),
        "transmission": d.transmission.kind,
        "phalanges": d.n,
        "parameters": _parameters(f),
        "joint_limits": [_deg_pair(x) for x in d.finger.limits],
        "joint1_limits": _deg_pair(d.finger.base_limits),
        "contacts": [{"k": list(c.k), "theta": list(c.theta), "cylinder": None if o is None else o[0].diameter}
                     for c, o in zip(f.contacts, (f.object_at(c) for c in f.contacts))],
        "contact": i,
        "sketch": api.sketch(f, i).svg(),
        "curves": {"joint": d.n, "theta_deg": np.degrees(th).tolist(), "forces": F.T.tolist()},
        "plane": plane,
        "stability_why_not": None if st is not None else a.stability_why_not,
        "analysis": a.to_dict(),
    }


# -- requirements as form fields -------------------------------------------------------------------
def _quantity(v: float, kind: str) -> float:
    return v * DISPLAY[kind][1] if kind in DISPLAY else v


def requirements_form(body: dict, limits: Limits) -> dict:
    """A requirements file, or a default one for a finger (its targets, lengths and spring fixed, the
    transmission free from half to twice its values), as the fields of the studio's form, in display units."""
    f = _load(body, limits)
    if isinstance(f, Requirements):
        req = f
    elif f.design.n > 2:
        req = _indexed_default(f)
    else:
        d = f.design
        params = {}
        for p in PARAMETERS:
            if p.file_key and p.applies_to(d.transmission.kind):
                v = p.get(d)
                free = p.part == "transmission" and p.kind == "length"
                params[p.name] = Free(v / 2, 2 * v) if free else Fixed(v)
        explicit = f.contacts[:len(f.contacts) - len(f.objects)]
        targets = tuple(Contact(c.k1, c.k2, c.theta2) for c in explicit) + tuple(f.objects)
        lim = (d.finger.theta2_min, d.finger.theta2_max) if d.finger.limited else None
        req = Requirements(d.transmission.kind, params, targets or (Contact(d.l1 / 2, d.l2 / 2, 0.7),),
                           getattr(d.transmission, "mode", "left"), lim, palm=f.palm, closing_ejection_free=True)
    if req.n > 2:
        return _indexed_form(req)
    rows = []
    for p in PARAMETERS:
        spec = req.params.get(p.name)
        if spec is None or p.file_key is None and p.name != "pulley_ratio":
            continue
        unit = DISPLAY[p.kind][0] if p.kind in DISPLAY else ""
        row = {"name": p.name, "unit": unit, "kind": p.kind}
        if isinstance(spec, Fixed):
            row |= {"mode": "fixed", "value": _quantity(spec.value, p.kind)}
        elif isinstance(spec, Free):
            row |= {"mode": "free", "min": _quantity(spec.lo, p.kind), "max": _quantity(spec.hi, p.kind)}
        elif isinstance(spec, FromCatalogue):
            row |= {"mode": "catalogue", "catalogue": spec.name, "min": _quantity(spec.values[0], p.kind),
                    "max": _quantity(spec.values[-1], p.kind), "parts": len(spec.values)}
        elif isinstance(spec, Tie):
            row |= {"mode": "tie", "other": spec.other, "times": spec.times}
        rows.append(row)
    targets = []
    for t in req.targets:
        if isinstance(t, Cylinder):
            targets.append({"type": "cylinder", "diameter": t.diameter * 1e3, "x": t.x * 1e3, "y": t.y * 1e3})
        else:
            targets.append({"type": "contact", "k1": t.k1 * 1e3, "k2": t.k2 * 1e3, "theta2": math.degrees(t.theta2)})
    lim = req.theta2_limits
    return {"transmission": req.transmission, "assembly_mode": req.assembly_mode, "parameters": rows,
            "targets": targets, "theta2_limits": None if lim is None else [math.degrees(x) for x in lim],
            "palm": None if req.palm is None else req.palm * 1e3,
            "forces": {"min": req.force_min, "max": req.force_max},
            "stability": {"closing_ejection_free": req.closing_ejection_free, "min_mu_star": req.min_mu_star},
            "objective": req.objective, "solver": {"starts": req.starts, "grid": req.grid},
            "build": {"precision": _mm(req.build.precision), "angle_precision": _deg(req.build.angle_precision),
                      "clearance": _mm(req.build.clearance),
                      "min_transmission_angle": _deg(req.build.min_transmission_angle)}}


def _indexed_default(f) -> Requirements:
    """The default requirements of an n-phalanx finger file: its own contacts and cylinders as targets, the lengths,
    springs, torque, joint 1's pulley and the four-bars' angles fixed, the other pulleys and the four-bars' lengths
    free from half to twice their values; the best isotropy (the n-phalanx default)."""
    d = f.design
    kind = d.transmission.kind
    params = {}
    for p in parameters(d.n, kind):
        v = p.get(d)
        free = p.slot[0] == "radii" and p.slot[1] > 0 or p.slot[0] == "stage" and p.kind == "length"
        params[p.name] = Free(v / 2, 2 * v) if free else Fixed(v)
    targets = tuple(Contact(k=c.k, theta=c.theta) for c in f.explicit_contacts()) + tuple(f.objects)
    if not targets:  # as a 2-phalanx finger without contacts: mid-phalanx, each joint mid-range
        targets = (Contact(k=tuple(x / 2 for x in d.finger.lengths),
                                 theta=(0.0,) + tuple(sum(d.finger.joint_range(j)) / 2 for j in range(2, d.n + 1))),)
    modes = tuple(s.mode for s in d.transmission.stages) if kind == "linkage" else "left"
    return Requirements(kind, params, targets, assembly_mode=modes, objective="best_isotropy", limits=d.finger.limits,
                        base_limits=d.finger.base_limits)


def _spec_row(spec, kind: str) -> dict:
    """One parameter spec of an n-phalanx requirements set as the form's fields, in display units."""
    if isinstance(spec, Fixed):
        return {"mode": "fixed", "value": _quantity(spec.value, kind)}
    if isinstance(spec, Free):
        return {"mode": "free", "min": _quantity(spec.lo, kind), "max": _quantity(spec.hi, kind),
                "start": None if spec.start is None else _quantity(spec.start, kind)}
    if isinstance(spec, FromCatalogue):
        out = {"min": _quantity(spec.values[0], kind), "max": _quantity(spec.values[-1], kind),
               "parts": len(spec.values)}
        if spec.name.startswith("step ") and spec.name not in catalogues.SHIPPED:  # { min, max, step }
            return out | {"mode": "step", "step": spec.name.removeprefix("step ")}
        return out | {"mode": "catalogue", "catalogue": spec.name}
    return {"mode": "tie", "other": spec.other, "times": spec.times}


def _indexed_form(req: Requirements) -> dict:
    """:func:`requirements_form` of an n-phalanx requirements set: each parameter of
    :func:`synth.model.parameters.parameters` (its group, what it is, and whether the file takes only a value),
    the targets (k [mm] per phalanx and θ [deg] per joint, θ1 first, or cylinders), the limits of each joint, the
    force bounds and the objective."""
    rows = []
    for p in req.parameters():
        spec = req.params.get(p.name)
        if spec is None:
            continue
        group, what = _what(p)
        rows.append({"name": p.name, "unit": DISPLAY[p.kind][0], "kind": p.kind, "group": group, "what": what,
                     "fixed_only": p.slot[0] not in ("lengths", "radii", "stage")} | _spec_row(spec, p.kind))
    targets = []
    for t in req.targets:
        if isinstance(t, Cylinder):
            targets.append({"type": "cylinder", "diameter": t.diameter * 1e3, "x": t.x * 1e3, "y": t.y * 1e3})
        else:
            targets.append({"type": "contact", "k": [x * 1e3 for x in t.k], "theta": [math.degrees(x) for x in t.theta]})
    return {"transmission": req.transmission, "phalanges": req.n,
            "assembly_mode": list(req.modes) if req.transmission == "linkage" else None, "parameters": rows,
            "targets": targets, "limits": [_deg_pair(x) for x in req.limits], "base_limits": _deg_pair(req.base_limits),
            "forces": {"min": req.force_min, "max": req.force_max}, "objective": req.objective}


def _mm(x):
    return None if x is None else x * 1e3


def _deg(x):
    return None if x is None else math.degrees(x)


# -- synthesis jobs ---------------------------------------------------------------------------------
def _design_job(text: str, conn) -> None:
    """In a child process: load, design, send ("progress", done, total) as it goes and ("done", json, toml),
    ("refused", message) or ("failed", message) at the end."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the server's to handle: it stops the children
    try:
        req = api.loads(text, "the toml text")
        if not isinstance(req, Requirements):
            raise InputError("toml", "a finger file", "is not a requirements file",
                             "send a file with [parameters] and [[targets]]")
        res = api.design(req, progress=lambda done, total: conn.send(("progress", int(done), int(total))))
        conn.send(("done", finite(res.to_dict()), res.toml() if res.success else None))
    except InputError as e:
        conn.send(("refused", str(e)))
    except Exception as e:  # a bug: reported, and the server goes on
        conn.send(("failed", f"internal error: {type(e).__name__}: {str(e)[:300]}"))
    finally:
        conn.close()


@dataclass
class Job:
    """One synthesis: its state (queued, running, done, refused, failed, timeout, stopped, killed) and what it
    sent."""

    id: str
    text: str
    state: str = "queued"
    created: float = field(default_factory=time.monotonic)
    started: float | None = None
    ended: float | None = None
    progress: tuple[int, int] | None = None
    result: dict | None = None
    toml: str | None = None
    error: str | None = None
    process: object = None
    finished: asyncio.Event = field(default_factory=asyncio.Event)

    def to_dict(self) -> dict:
        """The job as GET /api/jobs/{id} answers it: state, elapsed time [s], progress, and the result when done."""
        now = self.ended or time.monotonic()
        out = {"id": self.id, "state": self.state, "elapsed_s": now - (self.started or self.created),
               "progress": None if self.progress is None else {"done": self.progress[0], "total": self.progress[1]}}
        if self.result is not None:
            out |= {"result": self.result, "toml": self.toml}
        if self.error is not None:
            out["error"] = self.error
        return out


class Jobs:
    """Syntheses in child processes, at most ``limits.designs`` at once and ``limits.queued`` in all; each stopped
    at ``limits.design_s``. Children fork from a server process that has imported synth once (forkserver), so
    none shares the web server's threads and none pays the imports again."""

    def __init__(self, limits: Limits):
        self.limits = limits
        self.jobs: dict[str, Job] = {}
        self.ctx = multiprocessing.get_context("forkserver")
        self.ctx.set_forkserver_preload([__name__])
        self._slots: asyncio.Semaphore | None = None

    def active(self) -> int:
        """Jobs queued or running."""
        return sum(j.state in ("queued", "running") for j in self.jobs.values())

    def submit(self, text: str) -> Job:
        """A new job for the requirements file ``text``, started as soon as a slot is free (503 when full)."""
        if self.active() >= self.limits.queued:
            raise Refused(503, f"{self.limits.queued} syntheses are already queued or running; try again when one "
                               "has finished")
        job = Job(secrets.token_urlsafe(12), text)
        self.jobs[job.id] = job
        done = [j for j in self.jobs.values() if j.finished.is_set()]
        for j in sorted(done, key=lambda j: j.ended)[: max(0, len(done) - self.limits.kept_jobs)]:
            del self.jobs[j.id]
        asyncio.get_running_loop().create_task(self._run(job))
        return job

    async def _run(self, job: Job) -> None:
        if self._slots is None:
            self._slots = asyncio.Semaphore(self.limits.designs)
        async with self._slots:
            if job.state != "queued":  # stopped while it waited
                return
            parent, child = self.ctx.Pipe(duplex=False)
            proc = self.ctx.Process(target=_design_job, args=(job.text, child), daemon=True)
            job.process, job.state, job.started = proc, "running", time.monotonic()
            proc.start()
            child.close()
            try:
                with anyio.fail_after(self.limits.design_s):
                    while True:
                        msg = await anyio.to_thread.run_sync(_receive, parent, abandon_on_cancel=True)
                        if msg is None:
                            if job.state not in ("stopped", "shutdown"):
                                job.state = "killed"
                                job.error = "the synthesis process was ended before it answered (killed, or out of memory)"
                            break
                        if msg[0] == "progress":
                            job.progress = (msg[1], msg[2])
                            continue
                        if msg[0] == "done":
                            job.state, job.result, job.toml = "done", msg[1], msg[2]
                        else:
                            job.state, job.error = msg[0], msg[1]
                        break
            except TimeoutError:
                job.state = "timeout"
                job.error = f"the synthesis took longer than the server's limit of {self.limits.design_s:g} s"
            finally:
                if job.state == "running":
                    job.state = "stopped"
                if proc.is_alive():
                    proc.terminate()
                await anyio.to_thread.run_sync(proc.join, 5)
                parent.close()
                job.ended = time.monotonic()
                job.finished.set()

    def shutdown(self) -> None:
        """The server is stopping: every queued or running job ends (a 503 to whoever waits for it)."""
        for j in list(self.jobs.values()):
            if j.state in ("queued", "running"):
                self.stop(j)
                j.state, j.error = "shutdown", "the server is stopping; submit it again once it runs"

    def stop(self, job: Job) -> None:
        """Stop a job: a queued one never starts, a running one's process is terminated."""
        if job.state == "queued":
            job.state, job.ended = "stopped", time.monotonic()
            job.finished.set()
        elif job.state == "running" and job.process is not None:
            job.state = "stopped"
            job.process.terminate()


def _receive(conn):
    """The next message of a job's pipe, or None once the child has closed it."""
    try:
        return conn.recv()
    except (EOFError, OSError):
        return None


# -- the app --------------------------------------------------------------------------------------
class Studio:
    """The route handlers, sharing the start file, the limits, the analysis threads and the synthesis jobs."""

    def __init__(self, start: str | Path | None, limits: Limits):
        if start is None:
            self.text, self.name = resources.files(__package__).joinpath(EXAMPLE).read_text("utf-8"), EXAMPLE
        else:
            self.text, self.name = Path(start).read_text("utf-8"), Path(start).name
        first = api.loads(self.text, self.name)  # a bad file fails here, before the server starts
        self.kind = "requirements" if isinstance(first, Requirements) else "finger"
        self.limits = limits
        self.jobs = Jobs(limits)
        self.analyses = anyio.CapacityLimiter(limits.analyses)

    async def compute(self, fn, *args):
        """fn(*args) in a worker thread, bounded in number and in time (503 past the limit)."""
        try:
            with anyio.fail_after(self.limits.analyze_s):
                return await anyio.to_thread.run_sync(fn, *args, abandon_on_cancel=True, limiter=self.analyses)
        except TimeoutError:
            raise Refused(503, f"the computation took longer than the server's limit of {self.limits.analyze_s:g} "
                               "s; ask for less (fewer kappa box points, a lower resolution)") from None

    async def index(self, request: Request) -> Response:
        """GET /: the page."""
        return FileResponse(STATIC / "index.html", media_type="text/html")

    async def start(self, request: Request) -> Response:
        """GET /api/start: the file the server opened on, its kind and its text."""
        return _json({"kind": self.kind, "name": self.name, "toml": self.text})

    async def analyze(self, request: Request) -> Response:
        """POST /api/analyze {"toml"}: the JSON of synth analyze --json."""
        body = await _body(request, self.limits)
        return _json(await self.compute(lambda: api.analyze(_load(body, self.limits, api.FingerFile)).to_dict()))

    async def view(self, request: Request) -> Response:
        """POST /api/view: the live view of a finger with the requested changes (:func:`view`)."""
        body = await _body(request, self.limits, ("toml", "set", "theta2_limits", "contact"))
        return _json(await self.compute(view, body, self.limits))

    async def requirements(self, request: Request) -> Response:
        """POST /api/requirements {"toml"}: the form fields of a requirements file (:func:`requirements_form`)."""
        return _json(await self.compute(requirements_form, await _body(request, self.limits), self.limits))

    async def export(self, request: Request) -> Response:
        """POST /api/export {"toml", "format", "name"}: the file, as a download (``name``: the report's title)."""
        body = await _body(request, self.limits, ("toml", "format", "name"))
        fmt = body.get("format")
        if fmt not in EXPORTS:
            raise InputError("format", fmt, "is not an export format", "use one of " + ", ".join(EXPORTS))
        data = await self.compute(_export, body, fmt, self.limits)
        name, media = EXPORTS[fmt]
        return Response(data, media_type=media, headers={"content-disposition": f'attachment; filename="{name}"'})

    async def _submit(self, request: Request) -> Job:
        body = await _body(request, self.limits)
        _load(body, self.limits, Requirements)  # refuse bad input at once, before a process starts
        return self.jobs.submit(body["toml"])

    async def design(self, request: Request) -> Response:
        """POST /api/design {"toml"}: the JSON of synth design --json, once the synthesis has ended."""
        job = await self._submit(request)
        await job.finished.wait()
        return _job_answer(job)

    async def submit(self, request: Request) -> Response:
        """POST /api/jobs {"toml"}: a synthesis job (202), to follow with GET /api/jobs/{id}."""
        return _json((await self._submit(request)).to_dict(), 202)

    async def job(self, request: Request) -> Response:
        """GET (or DELETE: stop) /api/jobs/{id}[?wait=S]: a job's state, progress and result."""
        j = self.jobs.jobs.get(request.path_params["id"])
        if j is None:
            return _error(404, "no such job (finished jobs are kept for a while, then forgotten)")
        if request.method == "DELETE":
            self.jobs.stop(j)
        wait = request.query_params.get("wait")  # long poll: answer when the job ends, or after `wait` s (<= 30)
        if wait is not None:
            try:
                seconds = min(max(float(wait), 0.0), 30.0)
            except ValueError:
                raise InputError("wait", wait, "must be a number of seconds", "e.g. ?wait=10") from None
            with anyio.move_on_after(seconds):
                await j.finished.wait()
        return _json(j.to_dict())


def _answered(fn):
    """A handler whose refusals and bad input become a 4xx (or 503) with {"error": message}."""
    async def run(request: Request) -> Response:
        try:
            return await fn(request)
        except Refused as e:
            return _error(e.status, str(e))
        except InputError as e:
            return _error(400, str(e))
        except ClientDisconnect:
            return Response(status_code=499)
    return run


async def _not_found(request: Request, exc) -> Response:
    return _error(404, f"nothing at {request.url.path}; the page is at /, the API under /api/ (docs: How-to, The studio)")


async def _not_allowed(request: Request, exc) -> Response:
    allow = getattr(exc, "headers", None) or {}
    r = _error(405, f"{request.method} is not allowed on {request.url.path}"
               + (f"; use {allow['Allow']}" if "Allow" in allow else ""))
    r.headers.update(allow)
    return r


async def _internal(request: Request, exc) -> Response:  # a bug: one line, and the server goes on
    return _error(500, f"internal error: {type(exc).__name__}: {str(exc)[:300]} (please report it)")


def create_app(start: str | Path | None = None, limits: Limits = Limits()) -> Starlette:
    """The studio as an ASGI app, opening on ``start`` (a finger or requirements file; None: the example)."""
    s = Studio(start, limits)
    post = ["POST"]
    routes = [
        Route("/", s.index),
        Route("/api/start", _answered(s.start)),
        Route("/api/analyze", _answered(s.analyze), methods=post),
        Route("/api/view", _answered(s.view), methods=post),
        Route("/api/requirements", _answered(s.requirements), methods=post),
        Route("/api/export", _answered(s.export), methods=post),
        Route("/api/design", _answered(s.design), methods=post),
        Route("/api/jobs", _answered(s.submit), methods=post),
        Route("/api/jobs/{id}", _answered(s.job), methods=["GET", "DELETE"]),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    app = Starlette(routes=routes, exception_handlers={404: _not_found, 405: _not_allowed, Exception: _internal})
    app.state.studio = s  # the CLI stops its jobs when the server is asked to stop
    return app


def _job_answer(job: Job) -> Response:
    if job.state == "done":
        return _json(job.result)
    if job.state == "refused":
        return _error(400, job.error)
    if job.state in ("timeout", "killed", "shutdown"):
        return _error(503, job.error)
    if job.state == "stopped":
        return _error(409, "the synthesis was stopped (DELETE /api/jobs/ID) before it ended")
    return _error(500, job.error)


def _export(body: dict, fmt: str, limits: Limits) -> bytes:
    """The bytes of one export of the finger in ``body["toml"]``, made by the library as the CLI makes it."""
    f = _load(body, limits, api.FingerFile)
    if fmt == "toml":
        return api.to_toml(f).encode("utf-8")
    name = body.get("name")
    name = name[:80] if isinstance(name, str) and name.strip() else "synth studio"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / EXPORTS[fmt][0]
        if fmt == "pdf":
            api.report_pdf(f, path, name)
        else:
            api.export(f, path, source=name)
        return path.read_bytes()

