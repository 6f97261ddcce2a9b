"""Each class of bad input an outside review found, as a case: exit 2 with one line naming the field,
or, where the input is legal, a correct result. Plus outputs, atomic writes and signals."""
import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.test_cli import BASE, ROOT, run

TENDON_CAT = (ROOT / "problems/design_catalogue_tendon.toml").read_text()

FINGER_CASES = [
    # (old, new, field named in the one-line message)
    ('proximal_length = "50 mm"', 'proximal_length = "10**400 mm"', "finger.proximal_length"),
    ('proximal_length = "50 mm"', 'proximal_length = "9**9**9 mm"', "finger.proximal_length"),
    ('proximal_length = "50 mm"', 'proximal_length = "mm"', "finger.proximal_length"),
    ('theta2 = "30 deg"', 'theta2 = "50 count"', "contacts[0].theta2"),
    ('theta2 = "30 deg"', 'theta2 = "50 sr"', "contacts[0].theta2"),
    ('theta2 = "30 deg"', 'theta2 = "50 deg deg"', "contacts[0].theta2"),
    ('proximal_length = "50 mm"', 'proximal_length = "50 mm\\u0000"', "finger.proximal_length"),
    ('distal_pulley_radius = "4 mm"', 'distal_pulley_radius = "5e-324 m"', "transmission.distal_pulley_radius"),
    ('k1 = "25 mm"', 'k1 = "5e-324 m"', "contacts[0].k1"),
    ('proximal_length = "50 mm"', 'proximal_length = "45 km"', "finger.proximal_length"),
    ('[[contacts]]', '[spring]\nstiffness = "1 N*mm/rad"\nneutral_angle = "1e300 deg"\n[[contacts]]',
     "spring.neutral_angle"),
    ('[[contacts]]', '[actuation]\ntorque = "5e-324 N*m"\n[[contacts]]', "actuation.torque"),
    ('[[contacts]]', "deep = " + "[" * 3000 + "]" * 3000 + "\n[[contacts]]", "FILE"),
    ('[[contacts]]', "[" + ".".join(["a"] * 5000) + "]\n[[contacts]]", ""),
]


@pytest.mark.parametrize("old,new,field", FINGER_CASES, ids=[c[1][:24] for c in FINGER_CASES])
def test_bad_finger_file(tmp_path, capsys, old, new, field):
    p = tmp_path / "f.toml"
    p.write_text(BASE.replace(old, new, 1))
    t = time.perf_counter()
    rc, out, err = run(capsys, "analyze", p)
    assert time.perf_counter() - t < 5
    assert rc == 2 and out == "" and err.count("\n") == 1 and field in err, err
    assert len(err) < 400


def test_long_value_is_refused_quickly_and_not_repeated(tmp_path, capsys):
    p = tmp_path / "f.toml"
    p.write_text(BASE.replace('"50 mm"', '"' + "5" * 100_000 + ' mm"', 1))
    t = time.perf_counter()
    rc, _, err = run(capsys, "analyze", p)
    assert rc == 2 and time.perf_counter() - t < 1 and len(err) < 400


def test_not_utf8(tmp_path, capsys):
    p = tmp_path / "f.toml"
    p.write_bytes(BASE.replace('"50 mm"', '"50 \xb5m"', 1).encode("latin-1"))
    rc, _, err = run(capsys, "analyze", p)
    assert rc == 2 and "UTF-8" in err and err.count("\n") == 1


@pytest.mark.parametrize("path", ["/dev/zero", "."])
def test_device_or_directory_as_file(capsys, path):
    rc, _, err = run(capsys, "analyze", path)
    assert rc == 2 and err.count("\n") == 1


CATALOGUE_REFS = ['{ catalogue = 5 }', '{ catalogue = { x = 1 } }', '{ catalogue = ["a"] }', '{ catalogue = true }',
                  '{ catalogue = 1979-05-27 }', '{ catalogue = "gt2\\u0000" }', '{ catalogue = "/dev/zero" }',
                  '{ catalogue = "." }']


@pytest.mark.parametrize("ref", CATALOGUE_REFS)
def test_bad_catalogue_reference(tmp_path, capsys, ref):
    p = tmp_path / "r.toml"
    p.write_text(TENDON_CAT.replace('spring_stiffness = { catalogue = "torsion_springs" }', f"spring_stiffness = {ref}"))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and err.count("\n") == 1 and "catalogue" in err, err


@pytest.mark.parametrize("csv,words", [
    ("part\nA\n", "no value column"),
    ("part,length [mm]\nA," + "1" * 140_000 + "\n", "not a readable CSV"),
    ("part,length [mm]\nA,1e-300\n", "outside the range"),
    ("part,length [mm]\nA,5_0\n", "not a number"),
])
def test_bad_catalogue_file(tmp_path, capsys, csv, words):
    (tmp_path / "c.csv").write_text(csv)
    p = tmp_path / "r.toml"
    p.write_text(TENDON_CAT.replace('spring_stiffness = { catalogue = "torsion_springs" }\n', "")
                 .replace('distal_length = "40 mm"', 'distal_length = { catalogue = "c.csv" }'))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and err.count("\n") == 1 and words in err, err


def test_spring_catalogue_with_fixed_pulleys(tmp_path, capsys):
    """Valid: only the spring is a part. The MILP picks it; verified like any design."""
    p = tmp_path / "r.toml"
    p.write_text(TENDON_CAT.replace('proximal_pulley_radius = { catalogue = "gt2_pulleys" }', 'proximal_pulley_radius = "10 mm"')
                 .replace('distal_pulley_radius = { catalogue = "gt2_pulleys" }', 'distal_pulley_radius = "2.5 mm"')
                 .replace('min = "0.5 N"', 'min = "0.1 N"'))
    rc, out, err = run(capsys, "design", p, "--json")
    r = json.loads(out)
    assert rc == 0, err
    assert set(r["catalogue"]["parts"]) == {"spring_stiffness"}
    assert r["design"]["pulley_ratio"] == pytest.approx(0.25)


def test_tied_parameter_in_a_catalogue_design(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text(TENDON_CAT.replace('distal_length = "40 mm"',
                                    'distal_length = { same_as = "proximal_length", times = 0.6667 }'))
    rc, out, err = run(capsys, "design", p, "--json")
    r = json.loads(out)
    assert rc == 0, err
    assert r["design"]["distal_length"] == pytest.approx(0.6667 * r["design"]["proximal_length"])


def test_max_mu_star_without_targets(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text('[transmission]\ntype = "tendon"\n[parameters]\nproximal_length = "50 mm"\ndistal_length = "35 mm"\n'
                 'pulley_ratio = { min = 0.1, max = 0.9 }\n[finger]\ntheta2_min = "0 deg"\ntheta2_max = "90 deg"\n'
                 '[objective]\ntype = "max_mu_star"\n')
    rc, out, err = run(capsys, "design", p, "--json")
    r = json.loads(out)
    assert rc == 0, err
    assert r["verification"]["mu_star"] == pytest.approx(1.0) and "forces.min" not in r["requirements"]


@pytest.mark.parametrize("old,new,field", [
    ('coupler_length = { same_as = "crank_length" }', 'coupler_length = { same_as = { x = 1 } }',
     "parameters.coupler_length.same_as"),
    ('crank_length = { min = "5 mm", max = "200 mm" }', 'crank_length = { min = "-20 mm", max = "80 mm", step = "1 mm" }',
     "parameters.crank_length.min"),
])
def test_bad_specs(tmp_path, capsys, old, new, field):
    text = (ROOT / "problems/design_linkage_iop.toml").read_text()
    assert old in text
    p = tmp_path / "r.toml"
    p.write_text(text.replace(old, new))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and field in err and err.count("\n") == 1, err


def test_narrow_arc_linkage_has_a_mu_star(tmp_path, capsys):
    """Closes only on 179.8..180.2 deg, between the rows of the default grid: μ* is still defined, and
    every start reaches an arc end (a stop) at once, so μ* = 1 (checked by RK4 below)."""
    from synth import Design, Finger, Linkage
    from synth.criteria.stability import STABLE, integrate_fate, mu_star

    d = Design(Finger(0.05, 0.035), Linkage(0.01, 0.0300001, 0.01, 0.0))
    assert len(d.allowed_arcs()) == 1 and d.allowed_arcs()[0][1] - d.allowed_arcs()[0][0] < math.radians(0.5)
    mu = mu_star(d)
    lo, hi = d.allowed_arcs()[0]
    for k2 in (0.2, 0.5, 0.9):
        assert integrate_fate(d, k2 * d.l2, 0.5 * (lo + hi), step=1e-4) == STABLE
    assert mu.mu_star == pytest.approx(1.0, abs=0.02)


# -- atlas ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("extra,field", [
    (["--resolution", "-5"], "--resolution"), (["--resolution", "0"], "--resolution"),
    (["--resolution", "1"], "--resolution"), (["--resolution", "100000"], "--resolution"),
    (["--vary", "l2/l1=0.1:1:10000"], "--vary"), (["--out", ""], "--out"),
    (["--vary", "spring_stiffness=0Nmm/rad:10Nmm/rad:3"], "spring_stiffness"),
])
def test_bad_atlas(tmp_path, capsys, extra, field):
    args = ["atlas", ROOT / "problems/soft_gripper.toml", "--vary", "r2/r1=0.1:0.5:3", "--out", tmp_path / "a"]
    if "--out" in extra:
        args = args[:-2]
    if any("=" in e for e in extra):
        args = args[:2] + args[4:]
    if "--vary" in extra and "10000" in extra[1]:
        extra = extra + ["--vary", "r2/r1=0.1:0.5:1000"]
    rc, _, err = run(capsys, *args, *extra)
    assert rc == 2 and field in err and err.count("\n") == 1, err


def test_unreachable_scheduler(tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    t = time.perf_counter()
    rc, _, err = run(capsys, "atlas", ROOT / "problems/soft_gripper.toml", "--vary", "r2/r1=0.1:0.5:3",
                     "--out", tmp_path / "a", "--scheduler", "tcp://127.0.0.1:9")
    assert rc == 2 and "--scheduler" in err and time.perf_counter() - t < 30


# -- outputs --------------------------------------------------------------------------------------
def test_unwritable_out_is_refused_before_solving(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    t = time.perf_counter()
    rc, _, err = run(capsys, "design", ROOT / "problems/design_catalogue_tendon.toml", "--out", f)
    assert rc == 2 and "not a directory" in err and time.perf_counter() - t < 2
    rc, _, err = run(capsys, "analyze", ROOT / "problems/soft_gripper.toml", "--plot", f)
    assert rc == 2 and "--plot" in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write to read-only directories")
def test_read_only_out(tmp_path, capsys):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    rc, _, err = run(capsys, "design", ROOT / "problems/design_tendon_iop.toml", "--out", d)
    assert rc == 2 and "cannot be written" in err


def test_infeasible_design_writes_no_finger_file(tmp_path, capsys):
    (tmp_path / "design.toml").write_text("stale")
    rc, _, _ = run(capsys, "design", ROOT / "problems/design_infeasible.toml", "--out", tmp_path)
    assert rc == 1 and not (tmp_path / "design.toml").exists()
    assert json.loads((tmp_path / "design.json").read_text())["success"] is False


def test_writes_are_atomic(tmp_path, monkeypatch):
    """A failure during the write leaves the old file whole and no temporary file behind."""
    from synth.files.output import atomic

    f = tmp_path / "x.csv"
    f.write_text("old")

    def broken(tmp):
        tmp.write_text("new, half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic(f, broken)
    assert f.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["x.csv"]


# -- signals --------------------------------------------------------------------------------------
def _synth(*args):
    return subprocess.Popen([sys.executable, "-m", "synth", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
    return [int(x) for x in out]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_ctrl_c_stops_atlas_within_a_second(tmp_path):
    p = _synth("atlas", ROOT / "problems/soft_gripper.toml", "--vary", "r2/r1=0.05:0.95:91", "--vary",
               "l2/l1=0.3:2:86", "--out", tmp_path / "a")
    time.sleep(3)
    kids = _children(p.pid)
    p.send_signal(signal.SIGINT)
    t = time.perf_counter()
    _, err = p.communicate(timeout=10)
    assert time.perf_counter() - t < 1.5
    assert p.returncode == 130 and err.strip() == "synth: interrupted"
    time.sleep(0.5)
    assert not any(_alive(k) for k in kids)
    assert not (tmp_path / "a" / "atlas.csv").exists()


def test_workers_die_with_a_killed_parent(tmp_path):
    p = _synth("atlas", ROOT / "problems/soft_gripper.toml", "--vary", "r2/r1=0.05:0.95:91", "--vary",
               "l2/l1=0.3:2:86", "--out", tmp_path / "a")
    time.sleep(3)
    kids = _children(p.pid)
    assert kids
    p.kill()
    p.communicate()
    time.sleep(1)
    assert not any(_alive(k) for k in kids)


def test_ctrl_c_during_design_is_one_line(tmp_path):
    """A max-μ* design over three free parameters (a 11³ surrogate grid: several seconds)."""
    f = tmp_path / "r.toml"
    f.write_text((ROOT / "problems/design_tendon_iop.toml").read_text().replace('type = "isotropy"', 'type = "max_mu_star"')
                 .replace('actuation_torque = "0.5 N*m"',
                          'actuation_torque = "0.5 N*m"\nspring_stiffness = { min = "0 N*mm/rad", max = "50 N*mm/rad" }'))
    p = _synth("design", f)
    time.sleep(2.0)
    assert p.poll() is None, "the design finished before it could be interrupted"
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=10)
    assert p.returncode == 130 and err.strip() == "synth: interrupted", err


@settings(max_examples=25, deadline=None)
@given(eps=st.floats(1e-7, 1e-3), psi=st.floats(-math.pi, math.pi), a=st.floats(0.005, 0.02))
def test_narrow_arc_linkages_have_a_mu_star(eps, psi, a):
    """A four-bar that closes on a sliver around θ2 − ψ = π (a + b just above l1 − c): μ* is a number."""
    from synth import Design, Finger, Linkage
    from synth.criteria.stability import mu_star

    l1, c = 0.05, 0.01
    d = Design(Finger(l1, 0.035), Linkage(a, l1 - c - a + eps * l1, c, psi))
    arcs = d.allowed_arcs()
    assert arcs and sum(b - a_ for a_, b in arcs) < 0.2
    m = mu_star(d, 40)
    assert 0.0 <= m.mu_star <= 1.0 and math.isfinite(m.closing_ejection + m.opening_ejection + m.never_settles)
