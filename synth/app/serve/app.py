"""The studio's HTTP API and page (Starlette). Every number comes from the public API (:mod:`synth.app.api`):
this module reads requests, bounds their work and writes JSON in SI units.

Routes:

- ``GET /`` the page; ``GET /static/...`` its files, from one fixed directory of the package;
- ``POST /api/analyze`` ``{"toml"}`` → the JSON of ``synth analyze --json``;
- ``POST /api/design`` ``{"toml"}`` → the JSON of ``synth design --json`` (waits for the result);
- ``POST /api/export`` ``{"toml", "format"}`` → the file (``toml``, ``mjcf``, ``svg``, ``dxf``, ``pdf``, or ``parts``:
  a zip of the 3D parts, STL, parts.json, STEP and the mesh MJCF);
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
import contextlib
import difflib
import errno
import json
import math
import multiprocessing
import secrets
import signal
import tempfile
import threading
import time
import unicodedata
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
from ...model.errors import CapReached, InputError
from ...model.finger import Contact, Cylinder
from ...model.limits import MAX_CONTACTS
from ...model.parameters import PARAMETERS, parameters
from ...model.units import DISPLAY
from ...synthesis.requirements import Fixed, Free, FromCatalogue, Requirements, Tie
from .. import api

STATIC = Path(__file__).parent / "static"
EXAMPLE = "example_finger.toml"  # the page opens on it when no file is given
EXPORTS = {"toml": ("design.toml", "application/toml"), "mjcf": ("finger.xml", "application/xml"),
           "svg": ("finger.svg", "image/svg+xml"), "dxf": ("finger.dxf", "application/dxf"),
           "pdf": ("report.pdf", "application/pdf"),
           "parts": ("finger_parts.zip", "application/zip")}  # the 3D parts: STL, parts.json, STEP, mesh MJCF
FATE_CODES = "0123456789"


@dataclass(frozen=True)
class Limits:
    """What one request may cost. Requests over a cap are refused (4xx) before any work; work past its time is
    stopped (its process killed), not abandoned."""

    body_bytes: int = 1 << 20  #: request body [bytes]
    body_s: float = 10.0  #: time for a request body to arrive [s]; slower clients get a 408
    analyze_s: float = 20.0  #: time limit of an analysis or export [s]
    design_s: float = 600.0  #: time limit of a synthesis [s]
    analyses: int = 4  #: analyses, views and exports at once (one worker process each; the rest wait)
    designs: int = 2  #: syntheses at once (processes; the rest wait)
    queued: int = 8  #: syntheses waiting or running; beyond, 503
    kappa_points: int = 121  #: [kappa_box] points per axis
    resolution: int = 400  #: [mu_star] resolution
    contacts: int = 64  #: [[contacts]] and [[objects]] (or [[targets]]) together
    work: float = 1.5  #: contacts/contacts + (points/kappa_points)³ + (resolution/resolution)², at most
    worker_memory: int = 4 << 30  #: address space of each worker and synthesis process [bytes] (RLIMIT_AS)
    connections: int = 64  #: open connections (uvicorn's limit_concurrency; beyond, 503)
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


JSON_DIGITS = 30  # a JSON number in a request has at most this many digits


def _json_int(text: str) -> int:
    if len(text.lstrip("-")) > JSON_DIGITS:
        raise Refused(400, f"the request body has a number of {len(text.lstrip('-'))} digits; no value needs more "
                           f"than {JSON_DIGITS}")
    return int(text)


def _json_float(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):
        raise Refused(400, f"the request body has the number {text[:40]}, which is not finite (beyond ±1.8e308); "
                           "give a finite number")
    return x


def _json_constant(text: str):
    raise Refused(400, f"the request body has {text}, which is not JSON; give a finite number")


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
    try:
        with anyio.fail_after(limits.body_s):
            async for chunk in request.stream():
                n += len(chunk)
                if n > limits.body_bytes:
                    raise Refused(413, f"the request body is larger than {limits.body_bytes // 1024} KiB")
                chunks.append(chunk)
    except TimeoutError:
        raise Refused(408, f"the request body took longer than {limits.body_s:g} s to arrive; send it at once") from None
    try:
        obj = json.loads(b"".join(chunks).decode("utf-8"), parse_int=_json_int, parse_float=_json_float,
                         parse_constant=_json_constant)
    except Refused:
        raise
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
    check_work(f, limits)
    return f


def check_work(f, limits: Limits) -> float:
    """The work of a finger file or requirements set for the studio, counted before any is done: its contact
    situations and objects (or targets), its κ box's points³ and its μ* resolution², each as a share of its cap;
    a 4xx over any one cap or over ``limits.work`` together."""
    if isinstance(f, Requirements):
        count, what = len(f.targets), "targets"
        cube = square = 0.0
    else:
        count, what = len(f.contacts), "contact situations and objects"
        points = 0 if f.box is None else f.box.points
        cube, square = (points / limits.kappa_points) ** 3, (f.resolution / limits.resolution) ** 2
    if count > limits.contacts:
        raise InputError("contacts" if what != "targets" else "targets", f"{count} {what}",
                         f"is more than the studio computes ({limits.contacts})",
                         "keep the ones that matter here, or use the command line (up to "
                         f"{MAX_CONTACTS})")
    work = count / limits.contacts + cube + square
    if work > limits.work:
        raise InputError("toml", f"work {work:.2f}", f"is more than the studio's {limits.work:g}: {count} {what} "
                         f"({count / limits.contacts:.2f} of the cap), the kappa box ({cube:.2f}) and the mu* "
                         f"resolution ({square:.2f}) together",
                         "ask for fewer contacts, kappa box points or a lower mu* resolution, or use the command line")
    return work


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


# -- worker processes -------------------------------------------------------------------------------
def _die_with(lifeline, memory: int | None) -> None:
    """In a child process: end when the server ends, even by SIGKILL (PR_SET_PDEATHSIG for the forkserver that
    forked it; a thread that waits on ``lifeline``, a pipe whose only writer is the server, for the server
    itself), and cap its address space at ``memory`` bytes (a MemoryError, not the machine's swap)."""
    import ctypes
    import os

    try:  # Linux: SIGKILL when the parent (the forkserver) ends
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass

    def watch():
        try:
            lifeline.recv()  # the server never sends: this returns (EOFError) when the server is gone
        except (EOFError, OSError):
            pass
        os._exit(70)

    threading.Thread(target=watch, daemon=True, name="lifeline").start()
    if memory:  # after the thread: its stack is reserved already
        try:
            import resource

            resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        except (ImportError, ValueError, OSError):
            pass


TASKS = {}  # name -> function(*args) run in a worker process; filled below


def _worker(conn, lifeline, memory: int | None) -> None:
    """A worker process: run one task at a time (``(name, args)`` from ``conn``) and answer ("ok", value),
    ("input", message), ("refused", status, message) or ("failed", message). Matplotlib's global state is this
    process's own, so figures drawn here never meet another request's."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the server's to handle: it ends the workers
    _die_with(lifeline, memory)
    while True:
        try:
            name, args = conn.recv()
        except (EOFError, OSError):
            return
        try:
            out = ("ok", TASKS[name](*args))
        except InputError as e:
            out = ("input", str(e))
        except CapReached as e:
            out = ("refused", 422, str(e))
        except Refused as e:
            out = ("refused", e.status, str(e))
        except MemoryError:
            out = ("refused", 503, "the computation ran out of the server's memory per request; ask for less")
        except Exception as e:  # a bug (or no memory left for a file): one line, and the worker goes on
            out = ("refused", 503, "the computation ran out of the server's memory per request; ask for less") \
                if isinstance(e, OSError) and e.errno == errno.ENOMEM else \
                ("failed", f"internal error: {type(e).__name__}: {str(e)[:300]} (please report it)")
        try:
            conn.send(out)
        except (OSError, ValueError):
            return


class Worker:
    """One worker process and its pipe."""

    def __init__(self, ctx, lifeline, memory):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker, args=(child, lifeline, memory), daemon=True)
        self.process.start()
        child.close()

    def kill(self) -> None:
        """SIGKILL: the work stops now, whatever it was doing."""
        if self.process.is_alive():
            self.process.kill()
        self.process.join(5)
        self.conn.close()


class Workers:
    """At most ``limits.analyses`` tasks at once, each in a worker process of its own: one that passes its time
    limit, or whose client has gone, is killed (its slot comes back only once it has stopped) and replaced on
    the next request. Children fork from a server process that has imported synth once (forkserver)."""

    def __init__(self, ctx, lifeline, limits: Limits):
        self.ctx, self.lifeline, self.limits = ctx, lifeline, limits
        self.idle: list[Worker] = []
        self.busy: dict[int, Worker] = {}  #: pid -> the worker running a task
        self._slots: asyncio.Semaphore | None = None
        self.kills: list[tuple[int, float]] = []  #: (pid, seconds from the decision to the process gone) of each
        self.killed = threading.Event()  #: set at each kill (at a limit, or for a client that went away)
        self.started = threading.Event()  #: set each time a task is handed to a worker

    def warm(self) -> None:
        """Start one worker (and the forkserver) before the first request needs it."""
        if not self.idle:
            self.idle.append(Worker(self.ctx, self.lifeline, self.limits.worker_memory))

    async def run(self, name: str, args: tuple, gone=None):
        """TASKS[name](*args) in a worker within ``limits.analyze_s``; ``gone``: an awaitable that completes when
        the client has gone (the work then stops). Refused(503) past the limit, Refused(499) for a gone client."""
        if self._slots is None:
            self._slots = asyncio.Semaphore(self.limits.analyses)
        loop = asyncio.get_running_loop()
        async with self._slots:
            w = self.idle.pop() if self.idle else await anyio.to_thread.run_sync(
                Worker, self.ctx, self.lifeline, self.limits.worker_memory)
            answered = False
            self.busy[w.process.pid] = w
            ready = loop.create_future()
            fd = w.conn.fileno()
            loop.add_reader(fd, lambda: ready.done() or ready.set_result(None))
            waiting = {ready} | ({gone} if gone is not None else set())
            try:
                w.conn.send((name, args))
                self.started.set()
                done, _ = await asyncio.wait(waiting, timeout=self.limits.analyze_s,
                                             return_when=asyncio.FIRST_COMPLETED)
                if ready not in done:
                    if gone is not None and gone in done:
                        raise Refused(499, "the client went away; its computation was stopped")
                    raise Refused(503, f"the computation took longer than the server's limit of "
                                       f"{self.limits.analyze_s:g} s and was stopped; ask for less (fewer contacts, "
                                       "kappa box points or a lower resolution)")
                try:
                    msg = w.conn.recv()
                except (EOFError, OSError):
                    raise Refused(503, "the computation's process ended before it answered (out of memory?); "
                                       "ask for less") from None
                answered = True
            finally:
                loop.remove_reader(fd)
                del self.busy[w.process.pid]
                if answered:
                    self.idle.append(w)
                else:  # stopped: the slot is free only once the process is gone
                    t0 = time.monotonic()
                    await anyio.to_thread.run_sync(w.kill)
                    self.kills.append((w.process.pid, time.monotonic() - t0))
                    self.killed.set()
        if msg[0] == "ok":
            return msg[1]
        if msg[0] == "input":
            raise Refused(400, msg[1])
        if msg[0] == "refused":
            raise Refused(msg[1], msg[2])
        raise Refused(500, msg[1])

    def shutdown(self) -> None:
        """The server is stopping: every worker ends, idle or busy."""
        for w in self.idle + list(self.busy.values()):
            w.kill()
        self.idle.clear()


async def _gone(request: Request) -> None:
    """Returns once the client has hung up (after its body has been read)."""
    while True:
        msg = await request.receive()
        if msg["type"] == "http.disconnect":
            return


# -- synthesis jobs ---------------------------------------------------------------------------------
def _design_job(text: str, conn, lifeline=None, memory: int | None = None) -> None:
    """In a child process: load, design, send ("progress", done, total) as it goes and ("done", json, toml),
    ("refused", message) or ("failed", message) at the end."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the server's to handle: it stops the children
    if lifeline is not None:
        _die_with(lifeline, memory)
    try:
        req = api.loads(text, "the toml text")
        if not isinstance(req, Requirements):
            raise InputError("toml", "a finger file", "is not a requirements file",
                             "send a file with [parameters] and [[targets]]")
        res = api.design(req, progress=lambda done, total: conn.send(("progress", int(done), int(total))))
        conn.send(("done", finite(res.to_dict()), res.toml() if res.success else None))
    except InputError as e:
        conn.send(("refused", str(e)))
    except CapReached as e:
        conn.send(("cap", str(e)))
    except MemoryError:
        conn.send(("killed", "the synthesis ran out of the server's memory per process"))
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

    def __init__(self, limits: Limits, ctx=None, lifeline=None):
        self.limits = limits
        self.jobs: dict[str, Job] = {}
        self.ctx, self.lifeline = ctx or _context(), lifeline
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
            proc = self.ctx.Process(target=_design_job, args=(job.text, child, self.lifeline,
                                                              self.limits.worker_memory), daemon=True)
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
                    proc.kill()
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
            job.process.kill()


def _context():
    """The forkserver context every child forks from, with synth, its figures and matplotlib imported once."""
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([__name__, "synth.plots.figures", "matplotlib.backends.backend_pdf"])
    return ctx


def _receive(conn):
    """The next message of a job's pipe, or None once the child has closed it."""
    try:
        return conn.recv()
    except (EOFError, OSError):
        return None


# -- the app --------------------------------------------------------------------------------------
class Studio:
    """The route handlers, sharing the start file, the limits, the worker processes and the synthesis jobs."""

    def __init__(self, start: str | Path | None, limits: Limits):
        if start is None:
            self.text, self.name = resources.files(__package__).joinpath(EXAMPLE).read_text("utf-8"), EXAMPLE
        else:
            self.text, self.name = Path(start).read_text("utf-8"), Path(start).name
        first = api.loads(self.text, self.name)  # a bad file fails here, before the server starts
        self.kind = "requirements" if isinstance(first, Requirements) else "finger"
        self.limits = limits
        ctx = _context()
        self._lifeline, lifeline_w = ctx.Pipe(duplex=False)
        self._lifeline_w = lifeline_w  # never written: children see EOF on their end when the server is gone
        self.jobs = Jobs(limits, ctx, self._lifeline)
        self.workers = Workers(ctx, self._lifeline, limits)

    def close(self) -> None:
        """The server is stopping: every synthesis and worker ends."""
        self.jobs.shutdown()
        self.workers.shutdown()

    async def compute(self, request: Request, name: str, *args):
        """TASKS[name](*args) in a worker process, bounded in number and in time; stopped (the process killed) past
        the limit (503) or when the client hangs up."""
        gone = asyncio.ensure_future(_gone(request))
        try:
            return await self.workers.run(name, args, gone)
        finally:
            gone.cancel()

    async def index(self, request: Request) -> Response:
        """GET /: the page."""
        return FileResponse(STATIC / "index.html", media_type="text/html")

    async def start(self, request: Request) -> Response:
        """GET /api/start: the file the server opened on, its kind and its text."""
        return _json({"kind": self.kind, "name": self.name, "toml": self.text})

    async def analyze(self, request: Request) -> Response:
        """POST /api/analyze {"toml"}: the JSON of synth analyze --json."""
        body = await _body(request, self.limits)
        return _json(await self.compute(request, "analyze", body, self.limits))

    async def view(self, request: Request) -> Response:
        """POST /api/view: the live view of a finger with the requested changes (:func:`view`)."""
        body = await _body(request, self.limits, ("toml", "set", "theta2_limits", "contact"))
        return _json(await self.compute(request, "view", body, self.limits))

    async def requirements(self, request: Request) -> Response:
        """POST /api/requirements {"toml"}: the form fields of a requirements file (:func:`requirements_form`)."""
        return _json(await self.compute(request, "requirements", await _body(request, self.limits), self.limits))

    async def export(self, request: Request) -> Response:
        """POST /api/export {"toml", "format", "name"}: the file, as a download (``name``: the report's title)."""
        body = await _body(request, self.limits, ("toml", "format", "name"))
        fmt = body.get("format")
        if not isinstance(fmt, str) or fmt not in EXPORTS:
            raise InputError("format", fmt if isinstance(fmt, str) else JSON_TYPES.get(type(fmt), "a value"),
                             "is not an export format", "use one of " + ", ".join(EXPORTS))
        title(body.get("name"))  # a bad name is refused here, before a process is asked
        data = await self.compute(request, "export", body, fmt, self.limits)
        name, media = EXPORTS[fmt]
        return Response(data, media_type=media, headers={"content-disposition": f'attachment; filename="{name}"'})

    async def _submit(self, request: Request) -> Job:
        body = await _body(request, self.limits)
        await self.compute(request, "check", body, self.limits)  # bad input refused at once, in a worker
        return self.jobs.submit(body["toml"])

    async def design(self, request: Request) -> Response:
        """POST /api/design {"toml"}: the JSON of synth design --json, once the synthesis has ended (stopped if the
        client hangs up first)."""
        job = await self._submit(request)
        gone = asyncio.ensure_future(_gone(request))
        ended = asyncio.ensure_future(job.finished.wait())
        try:
            await asyncio.wait({gone, ended}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            gone.cancel()
            ended.cancel()
        if not job.finished.is_set():
            self.jobs.stop(job)
            return _error(499, "the client went away; its synthesis was stopped")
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
                seconds = float(wait)
            except ValueError:
                seconds = math.nan
            if not math.isfinite(seconds) or len(wait) > 20:
                raise InputError("wait", wait[:40], "must be a finite number of seconds", "e.g. ?wait=10 (at most 30)")
            with anyio.move_on_after(min(max(seconds, 0.0), 30.0)):
                await j.finished.wait()
        return _json(j.to_dict())


def _answered(fn):
    """A handler whose refusals and bad input become a 4xx (or 503) with {"error": message}."""
    async def run(request: Request) -> Response:
        try:
            return await fn(request)
        except Refused as e:
            r = _error(e.status, str(e))
            if e.status in (408, 413):  # the rest of the body is not read: the connection ends with the answer
                r.headers["connection"] = "close"
            return r
        except InputError as e:
            return _error(400, str(e))
        except ClientDisconnect:
            return Response(status_code=499)
    return run


def title(name) -> str:
    """The title a client gives an export (``name``): text of at most 80 characters without control characters or
    lone surrogates (None or blank: "synth studio"); InputError otherwise. Drawn as written ($ is no mathtext)."""
    if name is None or isinstance(name, str) and not name.strip():
        return "synth studio"
    if not isinstance(name, str):
        raise InputError("name", JSON_TYPES.get(type(name), "a value"), "must be a string: the report's title",
                         'e.g. "name": "my_finger.toml"')
    bad = next((c for c in name if unicodedata.category(c) in ("Cc", "Cs") and c not in "\t"), None)
    if bad is not None:
        raise InputError("name", name[:40].encode("utf-8", "backslashreplace").decode("ascii", "backslashreplace"),
                         f"has the character U+{ord(bad):04X}, which no title can show (a control character or a "
                         "lone surrogate)", "remove it")
    return name[:80]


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


LOOPBACK = ("127.0.0.1", "localhost", "::1")
SECURITY_HEADERS = [(b"x-frame-options", b"DENY"),
                    (b"content-security-policy", b"frame-ancestors 'none'; base-uri 'none'; form-action 'self'"),
                    (b"x-content-type-options", b"nosniff"), (b"referrer-policy", b"no-referrer"),
                    (b"cache-control", b"no-store")]
TOKEN_COOKIE = "synth_token"


def _hostname(host: str) -> str:
    """The name of a Host header or an Origin's authority, without its port: "[::1]:8050" → "::1"."""
    host = host.strip().lower()
    if host.startswith("["):
        return host[1:host.find("]")] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


class Guard:
    """Only the studio's own pages may use it (pure ASGI middleware, before any route):

    - a ``Host`` not among ``hosts`` is refused (421): a DNS-rebinding name resolving to 127.0.0.1 reads nothing;
    - a POST or DELETE whose ``Origin`` is not this server's own (``Sec-Fetch-Site`` cross-site included) is refused
      (403), and a POST whose content type is not ``application/json`` (415): another site's form or text/plain
      post starts nothing;
    - with a ``token`` (``--host`` beyond loopback), every request needs it: the ``synth_token`` cookie that
      ``/?token=...`` sets, or ``Authorization: Bearer ...`` (401 otherwise);
    - every answer says ``X-Frame-Options: DENY`` and ``Content-Security-Policy: frame-ancestors 'none'``."""

    def __init__(self, app, hosts, token: str | None = None):
        self.app, self.hosts, self.token = app, {h.lower().strip("[]") for h in hosts}, token

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        refusal = self._refusal(scope, headers)

        async def secured(message):
            if message["type"] == "http.response.start":
                message = dict(message)
                message["headers"] = list(message.get("headers", [])) + SECURITY_HEADERS
            await send(message)

        if refusal is not None:
            status, text = refusal
            return await JSONResponse({"error": text}, status_code=status)(scope, receive, secured)
        if self.token and scope["path"] == "/" and "token=" in scope.get("query_string", b"").decode("latin-1"):
            # the URL printed at start-up: keep the token in a cookie of this origin only, and drop it from the URL
            r = Response(status_code=303, headers={"location": "/"})
            r.set_cookie(TOKEN_COOKIE, self.token, httponly=True, samesite="strict")
            return await r(scope, receive, secured)
        return await self.app(scope, receive, secured)

    def _refusal(self, scope, headers) -> tuple[int, str] | None:
        host = headers.get("host", "")
        if _hostname(host) not in self.hosts:
            return 421, (f"Host {host[:60]!r} is not this server's address; open it as http://127.0.0.1:PORT/ (or the "
                         "address synth serve printed)")
        method = scope["method"]
        if method not in ("GET", "HEAD", "OPTIONS"):
            origin = headers.get("origin")
            if origin is not None and origin.lower() not in (f"http://{host.lower()}", f"https://{host.lower()}"):
                return 403, f"a request from the page {origin[:60]!r} may not use this studio; open the studio itself"
            if headers.get("sec-fetch-site", "same-origin") not in ("same-origin", "none"):
                return 403, "a request from another site may not use this studio; open the studio itself"
            ctype = headers.get("content-type", "").split(";")[0].strip().lower()
            if method == "POST" and ctype != "application/json":
                return 415, (f"the content type must be application/json, not {ctype[:40] or 'none'!r}; send "
                             '{"toml": "<the file\'s text>"} as JSON')
        if self.token:
            query = scope.get("query_string", b"").decode("latin-1")
            if scope["path"] == "/" and "token=" in query:
                given = query.split("token=", 1)[1].split("&")[0]
            else:
                cookies = dict(c.strip().split("=", 1) for c in headers.get("cookie", "").split(";") if "=" in c)
                auth = headers.get("authorization", "")
                given = cookies.get(TOKEN_COOKIE) or (auth[7:] if auth.lower().startswith("bearer ") else "")
            if not secrets.compare_digest(given.encode(), self.token.encode()):
                return 401, ("this studio needs its token: open the URL synth serve printed (…/?token=…), or send "
                             "Authorization: Bearer <token>")
        return None


def create_app(start: str | Path | None = None, limits: Limits = Limits(), hosts=LOOPBACK,
               token: str | None = None):
    """The studio as an ASGI app, opening on ``start`` (a finger or requirements file; None: the example), answering
    only requests whose Host is one of ``hosts`` (by name, any port), and with ``token`` only those that carry it
    (:class:`Guard`)."""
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

    @contextlib.asynccontextmanager
    async def lifespan(app):
        await anyio.to_thread.run_sync(s.workers.warm)  # the forkserver and one worker, before the first request
        try:
            yield
        finally:
            s.close()

    app = Starlette(routes=routes, exception_handlers={404: _not_found, 405: _not_allowed, Exception: _internal},
                    lifespan=lifespan)
    app.state.studio = s  # the CLI stops its jobs when the server is asked to stop
    guarded = Guard(app, hosts, token)
    guarded.state = app.state
    return guarded


def _job_answer(job: Job) -> Response:
    if job.state == "done":
        return _json(job.result)
    if job.state == "refused":
        return _error(400, job.error)
    if job.state == "cap":
        return _error(422, job.error)
    if job.state in ("timeout", "killed", "shutdown"):
        return _error(503, job.error)
    if job.state == "stopped":
        return _error(409, "the synthesis was stopped (DELETE /api/jobs/ID) before it ended")
    return _error(500, job.error)


def _parts_zip(f, tmp: Path, name: str) -> bytes:
    """The 3D parts as ``synth export`` makes them, zipped: one STL per printed part and parts.json, the STEP
    assembly and the MuJoCo model on those meshes (needs the cad extra)."""
    import zipfile

    d = tmp / "parts"
    d.mkdir()
    api.export(f, d, fmt="stl", source=name)
    api.export(f, d / "finger.step", source=name)
    api.export(f, d / "finger.xml", meshes=d)
    out = tmp / "parts.zip"
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for p in sorted(d.iterdir()):
            z.write(p, f"finger_parts/{p.name}")
    return out.read_bytes()


def _export(body: dict, fmt: str, limits: Limits) -> bytes:
    """The bytes of one export of the finger in ``body["toml"]``, made by the library as the CLI makes it."""
    f = _load(body, limits, api.FingerFile)
    if fmt == "toml":
        return api.to_toml(f).encode("utf-8")
    name = title(body.get("name"))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / EXPORTS[fmt][0]
        if fmt == "pdf":
            api.report_pdf(f, path, name)
        elif fmt == "parts":
            return _parts_zip(f, Path(tmp), name)
        else:
            api.export(f, path, source=name)
        return path.read_bytes()



def _analyze(body: dict, limits: Limits) -> dict:
    """The JSON of synth analyze --json of the finger in ``body["toml"]``."""
    return api.analyze(_load(body, limits, api.FingerFile)).to_dict()


def _check(body: dict, limits: Limits) -> None:
    """Refuse a bad requirements file before its synthesis is queued."""
    req = _load(body, limits, Requirements)
    api.nlp_rows(req)


TASKS |= {"analyze": _analyze, "view": view, "requirements": requirements_form, "export": _export, "check": _check}
