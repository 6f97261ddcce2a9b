"""Property-based fuzzing of the command line with mutated example files.

Every generated case must end with exit code 0, 1 or 2, print no traceback, emit JSON with finite
numbers only, and finish within a time limit. The default run is small; `-m slow` runs a larger one.
"""
import contextlib
import datetime
import io
import json
import math
import signal
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from synth.app.cli import main
from tests.oracle import eq2
from tests.test_cli import ANALYSIS, CHAINS, REQUIREMENTS, ROOT

LIMIT_S = 60
FAST_REQUIREMENTS = [p for p in REQUIREMENTS if "catalogue" not in p.name and "multi" not in p.name]

NASTY = ["", "mm", "50", "50 count", "50 sr", "50 deg deg", "10**400 mm", "9**9**9 mm", "1e400 mm", "5e-324 m",
         "1e-300 mm", "1e300 deg", "nan mm", "inf mm", "-0 mm", "50 mm\x00", "5_0 mm", "x" * 100_000, "50 µm",
         "free", "10 N*mm/rad", "0 N*m", "-20 mm", "1e9 N", "0.0001 mm", "50 m", "45 m", "0.045 mm", "30 deg",
         "-400 deg", "90", "0x10 mm", "５０ mm", "50 mm mm", "50 N", "1 rad"]
BIG = type("Big", (), {})()  # a TOML integer of 4400 digits (Python refuses to read more than 4300)
# the classes of issue 30's n-phalanx run: angles a turn outside the limits, negative forces, ties, dates, big integers
CHAIN_NASTY = ["720 deg", "-360 deg", "179 deg", "-179 deg", "-5 N", "0 N", "5 mm", "1e-9 mm"]
VALUES = st.one_of(st.sampled_from(NASTY), st.sampled_from(CHAIN_NASTY), st.just(BIG),
                   st.just(datetime.date(1979, 5, 27)), st.just({"same_as": "pulley_radii[1]"}),
                   st.just({"same_as": "lengths[0]"}), st.just({"same_as": "nothing"}), st.text(max_size=20), st.integers(-10**20, 10**20),
                   st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                   st.lists(st.sampled_from(NASTY), max_size=3), st.dictionaries(st.sampled_from(["x", "min", "catalogue", "same_as", "step"]),
                                                                                 st.sampled_from(NASTY + [5, True]), max_size=3),
                   st.just([[[[[[[[1]]]]]]]]), st.just({"catalogue": "/dev/zero"}), st.just({"catalogue": "."}),
                   st.just({"same_as": {"x": 1}}), st.just({"catalogue": 5}))


def _toml_value(v) -> str:
    if v is BIG:
        return "9" * 4400
    if isinstance(v, datetime.date):
        return v.isoformat()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False).replace("\\u0000", "\\u0000")
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() else json.dumps(k)


def dumps(doc: dict) -> str:
    """A small TOML writer: top-level tables, arrays of tables, everything else inline."""
    out, tables = [], []
    for k, v in doc.items():
        if isinstance(v, dict):
            tables.append((f"[{_key(k)}]", v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables += [(f"[[{_key(k)}]]", x) for x in v]
        else:
            out.append(f"{_key(k)} = {_toml_value(v)}")
    for head, body in tables:
        out.append(head)
        out += [f"{_key(k)} = {_toml_value(v)}" for k, v in body.items()]
    return "\n".join(out) + "\n"


@st.composite
def mutated(draw, files):
    path = draw(st.sampled_from(files))
    doc = tomllib.loads(path.read_text())
    for _ in range(draw(st.integers(0, 3))):
        tables = [k for k, v in doc.items() if isinstance(v, dict)] + \
                 [(k, i) for k, v in doc.items() if isinstance(v, list) for i in range(len(v)) if isinstance(v[i], dict)]
        if not tables:
            break
        where = draw(st.sampled_from(tables))
        table = doc[where] if isinstance(where, str) else doc[where[0]][where[1]]
        op = draw(st.sampled_from(["delete", "replace", "replace", "add", "scale"]))
        keys = list(table)
        if op == "delete" and keys:
            del table[draw(st.sampled_from(keys))]
        elif op in ("replace", "scale") and keys:
            k = draw(st.sampled_from(keys))
            if op == "scale" and isinstance(table[k], str) and " " in table[k]:
                num, unit = table[k].split(" ", 1)
                try:
                    table[k] = f"{num}e{draw(st.integers(-400, 400))} {unit}"
                except ValueError:
                    table[k] = draw(VALUES)
            else:
                table[k] = draw(VALUES)
        else:
            table[draw(st.sampled_from(["colour", "distal_lenght", "min", "theta2", "type", "step"]))] = draw(VALUES)
    text = dumps(doc)
    data = text.encode("utf-8")
    if draw(st.integers(0, 9)) == 0:  # an encoding that is not UTF-8
        data = text.encode("utf-8").replace("mm".encode(), b"\xb5m", 1) if "mm" in text else b"\xff\xfe" + data
    return path.name, data


class Timeout(BaseException):
    """The hang alarm: a BaseException, so that main()'s handler of internal errors (any Exception: exit 3) does not
    swallow it and report the alarm as a bug of synth."""


FIRED = []  # the alarm went off: inside IPOPT, CasADi turns the exception into an interrupt (synth exits 130)


def _alarm(signum, frame):
    FIRED.append(True)
    raise Timeout


def check(tmp_path, argv_tail, data, cmd):
    f = tmp_path / "case.toml"
    f.write_bytes(data)
    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    FIRED.clear()
    signal.alarm(LIMIT_S)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main([cmd, str(f), *argv_tail])
    except Timeout:
        pytest.fail(f"{cmd} took over {LIMIT_S} s on:\n{data[:2000]!r}")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    if FIRED:  # the alarm landed in IPOPT, which reported it as an interrupt: still a hang, not an exit code
        pytest.fail(f"{cmd} took over {LIMIT_S} s on:\n{data[:2000]!r}")
    e = err.getvalue()
    assert rc in (0, 1, 2), f"exit {rc}: {e}\n{data[:2000]!r}"
    assert "Traceback" not in e
    if rc == 2:
        assert e.count("\n") == 1, e
    if "--json" in argv_tail and out.getvalue().strip():
        js = json.loads(out.getvalue(), parse_constant=lambda c: pytest.fail(f"{c} in JSON on:\n{data[:2000]!r}"))
        if rc == 0:
            agree_with_eq2(js, cmd)
        return js
    return None


def agree_with_eq2(js: dict, cmd: str) -> None:
    """A 2-phalanx result's forces are eq. (2)'s for its own design: analyze's contacts, design's verified targets,
    each pareto point's least and greatest force bound by its own design (an independent computation)."""
    if cmd == "analyze" and "proximal_length" in js.get("design", {}):
        rows = js["contacts"]
    elif cmd == "design" and js.get("design") and "proximal_length" in js["design"]:
        rows = [t for t in js["verification"]["targets"] if t["on_finger"]]
    else:
        return
    d = js["design"]
    for r in rows:
        f1, f2 = eq2(d, r["k1"], r["k2"], r["theta2"])
        scale = abs(f1) + abs(f2) + d["actuation_torque"] / d["proximal_length"]
        assert abs(r["f1"] - f1) <= 1e-7 * scale and abs(r["f2"] - f2) <= 1e-7 * scale, (r, f1, f2)


SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
                derandomize=True)


@settings(max_examples=60, **SETTINGS)
@given(case=mutated(ANALYSIS))
def test_fuzz_analyze(tmp_path, case):
    check(tmp_path, ["--json"], case[1], "analyze")


@settings(max_examples=25, **SETTINGS)
@given(case=mutated(FAST_REQUIREMENTS))
def test_fuzz_design(tmp_path, case):
    check(tmp_path, ["--json"], case[1], "design")


@settings(max_examples=10, **SETTINGS)
@given(case=mutated(ANALYSIS), vary=st.sampled_from(["r2/r1=0.1:0.5:3", "distal_length=20mm:40mm:2",
                                                     "output_angle=60deg:120deg:2", "l2/l1=0.5:1:2"]))
def test_fuzz_atlas(tmp_path, case, vary):
    check(tmp_path, ["--vary", vary, "--out", str(tmp_path / "atlas"), "--json", "--resolution", "8"], case[1], "atlas")


TOLERANCED = [p for p in ANALYSIS if "[tolerances]" in p.read_text()]
PARETO = [ROOT / "problems/pareto_tendon.toml", ROOT / "problems/design_robust_tendon.toml"]


@settings(max_examples=10, **SETTINGS)
@given(case=mutated(TOLERANCED))
def test_fuzz_robust(tmp_path, case):
    check(tmp_path, ["--json", "--samples", "64"], case[1], "robust")


@settings(max_examples=10, **SETTINGS)
@given(case=mutated(PARETO), objectives=st.sampled_from(["isotropy_error,length", "min_force,max_force",
                                                         "isotropy_error,length,min_force"]))
def test_fuzz_pareto(tmp_path, case, objectives):
    """Every front is non-dominated and each point's objectives are its own design's: the length is l1 + l2, the
    forces are eq. (2)'s at the file's targets (computed here), and no point is beaten on every objective."""
    js = check(tmp_path, ["--json", "--objectives", objectives, "--points", "3"], case[1], "pareto")
    if not js or not js.get("success"):
        return
    targets = [t for t in tomllib.loads(case[1].decode()).get("targets", []) if "k1" in t]
    sense = {o["name"]: 1 if o["sense"] == "min" else -1 for o in js["objectives"]}
    pts = []
    for p in js["points"]:
        d, obj = p["design"], p["objectives"]
        if "length" in obj:
            assert obj["length"] == pytest.approx(d["proximal_length"] + d["distal_length"], rel=1e-12)
        if targets and len(targets) == len(tomllib.loads(case[1].decode())["targets"]):
            from synth.model.units import parse

            F = [f for t in targets for f in eq2(d, parse(t["k1"], "length", "k1"), parse(t["k2"], "length", "k2"),
                                                  parse(t["theta2"], "angle", "theta2"))]
            for name, want in (("min_force", min(F)), ("max_force", max(F))):
                if name in obj:
                    assert obj[name] == pytest.approx(want, rel=1e-7, abs=1e-9)
        pts.append([sense[k] * v for k, v in obj.items() if k in sense])
    for a in pts:
        assert not any(all(x <= y - 1e-9 * max(1.0, abs(y)) for x, y in zip(b, a)) for b in pts), pts


CHAIN_FINGERS = [p for p in CHAINS if "[parameters]" not in p.read_text()]
CHAIN_REQUIREMENTS = [ROOT / "problems/three_phalanx_design.toml"]


def _with_tolerances(data: bytes) -> bytes:
    return data + b'\n[tolerances]\nlengths = "0.1 mm"\n' if b"[tolerances]" not in data else data


@settings(max_examples=40, **SETTINGS)
@given(case=mutated(CHAIN_FINGERS))
def test_fuzz_chain_analyze(tmp_path, case):
    """n-phalanx finger files with the classes of issue 30 (non-table contacts, angles a turn away, big integers,
    dates): exit 0, 1 or 2, one line, never exit 3."""
    check(tmp_path, ["--json"], case[1], "analyze")


@settings(max_examples=15, **SETTINGS)
@given(case=mutated(CHAIN_FINGERS), cmd=st.sampled_from(["export", "robust"]))
def test_fuzz_chain_export_and_robust(tmp_path, case, cmd):
    tail = ["--format", "svg", "--out", str(tmp_path / "x.svg")] if cmd == "export" else ["--json", "--samples", "16"]
    check(tmp_path, tail, _with_tolerances(case[1]) if cmd == "robust" else case[1], cmd)


@settings(max_examples=10, **SETTINGS)
@given(case=mutated(CHAIN_REQUIREMENTS))
def test_fuzz_chain_design(tmp_path, case):
    check(tmp_path, ["--json"], case[1], "design")


@pytest.mark.slow
@settings(max_examples=600, **(SETTINGS | {"derandomize": False}))
@given(case=mutated(ANALYSIS + REQUIREMENTS))
def test_fuzz_many(tmp_path, case):
    cmd = "design" if "[parameters]" in case[1].decode("utf-8", "replace") else "analyze"
    check(tmp_path, ["--json"], case[1], cmd)


# -- the classes of issue: sweeps over invalid and extreme ranges, extreme bounds on every free parameter ---------
EXTREMES = ["-1", "0", "1e-300", "5e-324", "1e300", "-1e300", "1e-12", "1e3"]


def _sweep(name: str, lo: str, hi: str) -> str:
    from synth.synthesis.atlas import VARY

    unit = {"length": " mm", "angle": " deg", "stiffness": " N*mm/rad", "torque": " N*m"}.get(VARY[name], "")
    return f"{name}={lo}{unit}:{hi}{unit}:3"


def _atlas_cases():
    from synth.synthesis.atlas import VARY

    for name in VARY:
        for lo, hi in (("-1", "1"), ("-2", "-1"), ("1e300", "1e301"), ("5e-324", "1e-300"), ("0", "0.5")):
            yield name, lo, hi


@pytest.mark.parametrize("name,lo,hi", list(_atlas_cases()), ids=lambda v: str(v))
def test_atlas_over_invalid_and_extreme_ranges(name, lo, hi, tmp_path):
    """Every sweepable parameter over negative, zero, denormal and huge ranges: exit 0 with the invalid
    points blank and counted, or exit 2 with one line; never an internal error."""
    path = ROOT / ("problems/linkage_spring.toml" if name in ("crank_length", "coupler_length", "output_length",
                                                              "output_angle", "a/l1", "b/l1", "c/l1")
                   else "problems/soft_gripper.toml")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["atlas", str(path), "--vary", _sweep(name, lo, hi), "--out", str(tmp_path / "a"), "--json",
                   "--resolution", "8"])
    assert rc in (0, 2), err.getvalue()
    if rc == 2:
        assert err.getvalue().count("\n") == 1
    else:
        res = json.loads(out.getvalue(), parse_constant=lambda c: pytest.fail(c))
        assert res["invalid_points"] <= 3 and (res["min"] is None) == (res["invalid_points"] == 3)


def _free_parameters():
    for p in REQUIREMENTS:
        doc = tomllib.loads(p.read_text())
        for name, spec in doc.get("parameters", {}).items():
            if isinstance(spec, dict) and ("min" in spec or "max" in spec):
                # the README's file: 5-10 s a case with its closing and clearance requirements, in the slow pass
                yield pytest.param(p, name, marks=pytest.mark.slow) if p.name == "design_multi_object.toml" else (p, name)


@pytest.mark.parametrize("path,name", list(_free_parameters()), ids=lambda v: getattr(v, "name", v))
def test_extreme_bounds_on_every_free_parameter(path, name, tmp_path):
    """min or max at 1e±300 and denormals, on every free parameter of every requirements example: exit 1 or 2
    with one line (or a design), never an internal error."""
    doc = tomllib.loads(path.read_text())
    spec = doc["parameters"][name]
    unit = next((u for u in (" mm", " deg", " N*mm/rad", " N*m") if isinstance(spec.get("min", spec.get("max")), str)
                 and spec.get("min", spec.get("max")).endswith(u.strip())), "")
    for side, v in (("max", "1e300"), ("min", "5e-324"), ("min", "1e-300"), ("max", "1e-300")):
        doc["parameters"][name] = {**spec, side: f"{v}{unit}" if unit else float(v)}
        check(tmp_path, ["--json"], dumps(doc).encode(), "design")
