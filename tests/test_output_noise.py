"""What every command prints over the examples in problems/ carries no noise: no value at round-off shown as if it
meant something (2.96e-12 N, "kappa min 1.295e-16"), no dimension with solver digits ("44.9999998736 mm"), no
"None", no internal type name, no doubled unit, no list of angles with one unit ("theta = 14.14, 9 deg"), and a
catalogue runner-up is never shown better than the pick.

The designs of every requirements file run with -m slow; the default run takes the quick ones."""
import json
import re
from decimal import Decimal

import numpy as np
import pytest

from tests.test_cli import ROOT, run

PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
FINGERS = [p for p in PROBLEMS if "[parameters]" not in p.read_text()]
REQUIREMENTS = [p for p in PROBLEMS if "[parameters]" in p.read_text()]
QUICK = {"design_tendon_iop.toml", "design_infeasible.toml", "design_catalogue_linkage.toml",
         "design_catalogue_rounding.toml", "design_robust_tendon.toml", "three_phalanx_design.toml"}

NOISE = [
    (r"°°", "a doubled degree sign"),
    (r"\d(\.\d+)?e-(1\d|0[89])\b", "a value at round-off printed as a number"),
    (r"\bNone\b", "None"),
    (r"\b(AnalysisInput|FingerFile|SolveResult|Verification|Outcome|TargetCheck|CatalogueReport|PartChoice|"
     r"Toleranced|NLPProblem|Section)\b|object at 0x", "an internal type name"),
    (r"theta = [-\d.]+, [-\d.]+", "several joint angles under one unit"),
    (r"\bstage \d", "a stage named otherwise than stages[k]"),
    (r"\bc_j\b|least c_?\d|\bc > 0", "the drive's torque per unit Ta called c, the output link's length"),
    (r"\bfrom (-?[\d.]+ \w+) to \1(?![\d.])|\b(-?[\d.]+ \w+) <= \2(?![\d.])", "a tautology: from 0 deg to 0 deg"),
]
DIMENSION = re.compile(r"(-?\d+\.\d+)\s?(mm|deg|N·mm|N)\b")
# a value as a finger file writes it, and the tolerance it is written to (relative): the shortest decimal within
# it, so at most 8 significant digits, and never a bound or short decimal plus noise (44.9999998736, 30.00000003);
# a value that sets f1 = f2 exactly keeps the digits that exactness needs
WRITTEN = re.compile(r'"(-?\d+(?:\.\d+)?) (mm|deg|N\*mm/rad|N\*mm|N\*m)"')
TOLERANCE = 1e-7


def _catalogue_values() -> set[str]:
    """The values of the shipped catalogues as they are written there: a part's value is shown as its catalogue
    gives it."""
    out = set()
    for csv in (ROOT / "synth/files/catalogues").glob("*.csv"):
        for line in csv.read_text().splitlines():
            if line and not line.startswith(("#", "part")):
                out.update(line.split(",")[1:])
    return out


CATALOGUE = _catalogue_values()


def _written_noise(text: str, exact: bool = False) -> list[str]:
    """Each written value of a finger file with more digits than the tolerance needs (a catalogue's part aside;
    ``exact``: an exactly isotropic design, whose values may keep more)."""
    out = []
    for m in WRITTEN.finditer(text):
        v, n = float(m.group(1)), len(Decimal(m.group(1)).normalize().as_tuple().digits)
        if m.group(1) in CATALOGUE:
            continue
        if n > 8 and not exact:
            out.append(f"solver digits in a written value: {m.group(0)}")
        elif any(abs(float(f"{v:.{k}g}") - v) <= TOLERANCE * abs(v) for k in range(1, n if n <= 8 else 7)):
            out.append(f"solver noise around a round value: {m.group(0)}")
    return out


def noise(text: str, written: bool = False, exact: bool = False) -> list[str]:
    """Each noisy piece of ``text``, with what it is; ``written``: a file (design.toml), whose values are written
    to TOLERANCE (``exact``: of an exactly isotropic design)."""
    out = [f"{why}: {m.group(0)!r} in {text[max(0, m.start() - 40):m.end() + 20]!r}"
           for pattern, why in NOISE for m in re.finditer(pattern, text)]
    out += _written_noise(text, exact) if written else []
    for m in DIMENSION.finditer(text) if not written else ():
        digits = len(m.group(1).lstrip("-").replace(".", "").lstrip("0"))
        if digits >= 8 and m.group(1) not in CATALOGUE:
            out.append(f"solver digits in a dimension: {m.group(0)!r}")
    return out


def test_the_noise_rules_catch_what_the_issue_saw():
    """The rules themselves: each example of issue 32 is caught, and clean text passes."""
    for bad in ('crank_length = "44.9999998736 mm"', 'l = "30.00000003 mm"', 'a = "34.9999995 mm"',
                'coupler_length = "59.9825885067 mm"', 'psi = "60.0000003507 deg"'):
        assert noise(bad, written=True), bad
    assert not noise('coupler_length = "59.98259 mm"; r2 = "3.999999 mm"; r = "5.092958 mm"', written=True)
    assert noise('r2 = "3.24582562663 mm"', written=True) and not noise('r2 = "3.24582562663 mm"', True, exact=True)
    for bad in ('crank_length = "44.9999998736 mm"', "max 2.15, min 1.295e-16, mean 0.5", "θ2 = 87.8°°",
                "requirements = 'AnalysisInput': is not a requirements set", "at theta = 14.14, 9 deg",
                "four-bar on stage 1", "value None", "(least c3 = 0.00181)", "least torque, c_j = 0.03", "on its way from 0 deg to 0 deg",
                "gap 0 deg <= 0 deg"):
        assert noise(bad), bad
    assert not noise('crank_length = "45 mm"; coupler_length = "59.9826 mm"; r = 5.092958 mm; kappa min 0; '
                     "theta2 = 14.14 deg, theta3 = 9 deg; stages[0].crank_length; f1 = 8.3326e-06 N")


@pytest.mark.parametrize("path", FINGERS, ids=lambda p: p.name)
def test_analyze_and_robust_print_no_noise(path, capsys):
    """analyze's text and the report's rows (soft_gripper's f1 at round-off read -8.882e-15 N in the report, 0 N in
    the text), and robust's text."""
    from synth.app import api
    from synth.exports.report import analysis_checks, key_numbers

    rc, out, err = run(capsys, "analyze", path)
    assert rc == 0, err
    assert not noise(out + err), noise(out + err)[:3]
    a = api.analyze(path)
    rows = "\n".join(" | ".join(map(str, r)) for r in analysis_checks(a) + key_numbers(a))
    assert not noise(rows), noise(rows)[:3]
    if "[tolerances]" in path.read_text():
        rc, out, err = run(capsys, "robust", path, "--samples", "64")
        assert rc == 0, err
        assert not noise(out + err), noise(out + err)[:3]


@pytest.mark.parametrize("path", [p for p in FINGERS if "[tolerances]" not in p.read_text()][:3] +
                         [ROOT / "problems/three_phalanx_linkage.toml"], ids=lambda p: p.name)
def test_export_says_where_it_drew_in_words(path, tmp_path, capsys):
    rc, out, err = run(capsys, "export", path, "--format", "svg", "--out", tmp_path / "f.svg")
    assert rc == 0, err
    assert not noise(out + err), noise(out + err)
    assert not noise((tmp_path / "f.svg").read_text())


def test_the_dxf_drawing_has_one_degree_sign(tmp_path, capsys):
    pytest.importorskip("ezdxf")
    rc, _, err = run(capsys, "export", ROOT / "problems/linkage_spring.toml", "--format", "dxf", "--out",
                     tmp_path / "f.dxf")
    assert rc == 0, err
    assert "°°" not in (tmp_path / "f.dxf").read_text(errors="replace")


# the designs whose optimum sits on an active requirement: three_phalanx_linkage_design's crank of stages[1] at its
# max, where 35 mm gives f1 = 1 N - 1e-6 N < forces.min unless the other values are rounded the other way; and
# pareto_tendon's r2 = 4 mm - 1.3e-6 mm, where 4 mm puts target 1 on the equilibrium curve (f1 = 0, forces.min
# needs f1 > 0), and 4 mm is 3.3e-7 away: beyond the tolerance, it is written 3.999999 mm
ACTIVE = {"three_phalanx_linkage_design.toml": ['crank_length = "35 mm"', 'output_angle = "60 deg"'],
          "pareto_tendon.toml": ['distal_pulley_radius = "3.999999 mm"']}


def _design_params():
    return [pytest.param(p, id=p.name, marks=[] if p.name in QUICK or p.name in ACTIVE else [pytest.mark.slow])
            for p in REQUIREMENTS]


def _reread(path, toml):
    """The design written to ``toml``, read back and verified against the requirements file ``path`` again (its
    tolerance box too)."""
    from synth.app import api
    from synth.synthesis.synthesize import over_box
    from synth.synthesis.verify import verify

    req, d = api.load_requirements(path), api.load_finger(toml).design
    if req.catalogue_names():
        req = req.choose({n: req.parameter(n).get(d) for n in req.catalogue_names()})
    x = np.array([req.parameter(n).get(d) for n in req.free_names()])
    return over_box(req, verify(req, x), x)


@pytest.mark.parametrize("path", _design_params())
def test_design_prints_and_writes_no_noise(path, tmp_path, capsys):
    """Every written value at the tolerance, a value on its bound as the bound, and the written design, read back,
    meets every requirement the design met."""
    rc, out, err = run(capsys, "design", path, "--out", tmp_path / "d")
    assert rc in (0, 1), err
    assert not noise(out + err), noise(out + err)[:3]
    toml = tmp_path / "d/design.toml"
    if rc == 0:
        text, res = toml.read_text(), json.loads((tmp_path / "d/design.json").read_text())
        exact = res["verification"]["isotropy_exact"]
        assert not noise(text, True, exact), noise(text, True, exact)[:3]
        assert all(w in text for w in ACTIVE.get(path.name, [])), text
        met = {k for k, c in res["requirements"].items() if c["met"]}
        again = _reread(path, toml)
        assert again.ok and met <= {k for k, c in again.requirements.items() if c.met}, again.failed()
    _runners_up_never_better(out)


def _runners_up_never_better(text: str) -> None:
    pick = re.search(r"isotropy error (\S+) N with parts", text)
    if pick:
        for m in re.finditer(r"runner-up \d+: .*: isotropy error (\S+) N", text):
            assert float(m.group(1)) >= float(pick.group(1)), m.group(0)


def test_pareto_prints_no_noise_and_names_no_internal_type(capsys):
    rc, out, err = run(capsys, "pareto", ROOT / "problems/pareto_tendon.toml", "--objectives",
                       "isotropy_error,length", "--points", "4")
    assert rc == 0, err
    assert not noise(out + err), noise(out + err)[:3]
    rc, _, err = run(capsys, "pareto", ROOT / "problems/fig5_tendon.toml", "--objectives", "isotropy_error,length")
    assert rc == 2 and "is a finger file" in err and "synth analyze" in err and err.count("\n") == 1
    assert not noise(err), noise(err)


def test_a_catalogue_tie_is_a_tie_not_a_better_runner_up(capsys):
    """design_catalogue_linkage.toml's parts are exactly isotropic, and so are its runners-up (round-off apart):
    every one prints 0 N, the runners-up as ties of the pick."""
    rc, out, err = run(capsys, "design", ROOT / "problems/design_catalogue_linkage.toml")
    assert rc == 0, err
    assert "isotropy error 0 N with parts" in out
    runners = re.findall(r"runner-up \d+: .*", out)
    assert runners and all("isotropy error 0 N (ties the pick)" in r for r in runners), runners
    # its nearest parts are the pick's, which fail at the continuous optimum's psi: said so, not as a contradiction
    pick = [p.split(" = ")[1] for p in re.search(r"parts   (.*)", out).group(1).split(", ")]
    near = re.search(r"nearest parts to the continuous optimum: ([^:]*): (.*)", out)
    assert near.group(1).split(", ") == pick and "fail closing.drive at the continuous optimum's other values" in out


def test_exact_isotropy_prints_as_0_by_the_verifiers_own_rule():
    """What the text shows as 0 N of isotropy error is what the verification counts as exact isotropy."""
    from synth.model.units import ISOTROPY_ROUND_OFF, clean
    from synth.synthesis.verify import ISO_TOL

    assert ISOTROPY_ROUND_OFF == ISO_TOL
    assert clean(0.9e-6 * 4.0, 4.0, ISOTROPY_ROUND_OFF) == 0 and clean(1.1e-6 * 4.0, 4.0, ISOTROPY_ROUND_OFF) > 0


def test_no_output_calls_the_drive_coefficient_c_beside_the_output_link_c(capsys):
    """A linkage's output link is c (c2, c3 by stage in a drawing): the drive's least joint torque per unit Ta is
    not called c, in the text, the JSON or the report's checks."""
    from synth.app import api
    from synth.exports.report import analysis_checks

    drive = re.compile(r"\bc_j\b|least c_?\d|\bc > 0|c_\{?j")
    for path in (ROOT / "problems/three_phalanx_linkage.toml", ROOT / "problems/linkage_spring.toml"):
        for args in ((), ("--json",)):
            rc, out, err = run(capsys, "analyze", path, *args)
            assert rc == 0, err
            assert re.search(r'\bc (= )?\d|"output_length"', out)  # the output link is there
            assert not drive.search(out), drive.search(out)
        rows = analysis_checks(api.analyze(path))
        assert not [r for r in rows if any(drive.search(str(x)) for x in r)]
    rc, out, err = run(capsys, "design", ROOT / "problems/design_catalogue_linkage.toml", "--json")
    assert rc == 0 and '"closing.drive"' in out and not drive.search(out), drive.search(out)
