"""Each class of bad input an outside review found, as a case: exit 2 with one line naming the field,
or, where the input is legal, a correct result. Plus outputs, atomic writes and signals."""
import contextlib
import json
import math
import os
import re
import select
import signal
import subprocess
import sys
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.test_cli import BASE, ROOT, run

TENDON_CAT = (ROOT / "problems/design_catalogue_tendon.toml").read_text()

# No test here measures speed: waits are on events (a file, the child's workers, a process's end), and HANG
# only turns a hang into a failure. It is far above any normal duration, on a loaded machine too.
HANG = 60  # s


def _cli(*args):
    """synth in a child, for the inputs that could make it hang: (exit code, stdout, stderr)."""
    try:
        r = subprocess.run([sys.executable, "-m", "synth", *map(str, args)], capture_output=True, text=True,
                           timeout=HANG, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail(f"synth {' '.join(map(str, args))} still running after {HANG} s: it hangs")
    return r.returncode, r.stdout, r.stderr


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
def test_bad_finger_file(tmp_path, old, new, field):
    p = tmp_path / "f.toml"
    p.write_text(BASE.replace(old, new, 1))
    rc, out, err = _cli("analyze", p)  # refused, not evaluated: a hang fails (no clock: see HANG)
    assert rc == 2 and out == "" and err.count("\n") == 1 and field in err, err
    assert len(err) < 400


def test_long_value_is_refused_quickly_and_not_repeated(tmp_path):
    p = tmp_path / "f.toml"
    p.write_text(BASE.replace('"50 mm"', '"' + "5" * 100_000 + ' mm"', 1))
    rc, out, err = _cli("analyze", p)  # a pattern that backtracks on it would hang: that fails (see HANG)
    assert rc == 2 and out == "" and err.count("\n") == 1 and len(err) < 400, err[:400]
    # the message names the field, says how long the value is and how to write one, and shows only its ends
    assert "finger.proximal_length" in err and "100003 characters" in err and 'like "50 mm"' in err
    assert "5" * 100 not in err and "..." in err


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
    assert r["verification"]["mu_star"] == pytest.approx(1.0, abs=5e-5) and "forces.min" not in r["requirements"]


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
    from synth.analysis.stability import STABLE, integrate_fate, mu_star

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


@pytest.mark.slow  # > 8 s; .ci/run runs it with -m slow
def test_unreachable_scheduler(tmp_path):
    """Refused, not waited for: a child that keeps trying fails the test (see HANG)."""
    pytest.importorskip("dask.distributed")
    rc, _, err = _cli("atlas", ROOT / "problems/soft_gripper.toml", "--vary", "r2/r1=0.1:0.5:3",
                      "--out", tmp_path / "a", "--scheduler", "tcp://127.0.0.1:9")
    assert rc == 2 and "--scheduler" in err and err.count("\n") == 1, err
    assert not (tmp_path / "a" / "atlas.csv").exists()


# -- outputs --------------------------------------------------------------------------------------
def test_unwritable_out_is_refused_before_solving(tmp_path, capsys, monkeypatch):
    """Before any work: the solver and the analysis fail the test if they are called at all."""
    def no_work(*args, **kwargs):
        pytest.fail("the output path was checked only after the work had started")

    monkeypatch.setattr("synth.app.api.synthesize", no_work)  # the names the API calls
    monkeypatch.setattr("synth.analysis.analysis.analyze", no_work)
    f = tmp_path / "file"
    f.write_text("x")
    rc, _, err = run(capsys, "design", ROOT / "problems/design_catalogue_tendon.toml", "--out", f)
    assert rc == 2 and "not a directory" in err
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


# -- signals ---------------------------------------------------------------------------------------
# Each child is sent its signal once it is seen at work, not after a pause, on a workload far longer than that.
# A sweep of 1000 x 1000 designs: some 10 CPU-minutes, where a signal comes within seconds of the start.
BIG_ATLAS = ("atlas", ROOT / "problems/soft_gripper.toml", "--vary", "r2/r1=0.05:0.95:1000", "--vary",
             "l2/l1=0.3:2:1000")
# synth as a terminal starts it: with Ctrl-C's default handler even if this run inherited SIGINT ignored
# (a background job does), which the child would inherit, and then never see the signal
_AS_FROM_A_TERMINAL = ("import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
                       "runpy.run_module('synth', run_name='__main__', alter_sys=True)")


class _Children:
    """synth in children (pipes for stdout and stderr), and pidfds of their pool workers; at the end of the
    test whatever still runs is killed, so a failure leaves nothing behind."""

    def __init__(self):
        self.procs: list[subprocess.Popen] = []
        self.pidfds: list[int] = []

    def start(self, *args) -> subprocess.Popen:
        self.procs.append(subprocess.Popen([sys.executable, "-c", _AS_FROM_A_TERMINAL, *map(str, args)],
                                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
        return self.procs[-1]

    def end(self) -> None:
        for fd in self.pidfds:
            with contextlib.suppress(ProcessLookupError):
                signal.pidfd_send_signal(fd, signal.SIGKILL)
            os.close(fd)
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            p.wait()
            p.stdout.close()  # not communicate(): a worker that outlived p would hold the pipes open
            p.stderr.close()


@pytest.fixture
def synth():
    children = _Children()
    yield children
    children.end()


def _until(p, what: str, found):
    """found()'s first true value, polled while child p works (each pause is a wait on p's end). p ending
    first fails the test; so does a hang (HANG s): neither is a measure of speed."""
    give_up = time.monotonic() + HANG
    while not (got := found()):
        try:
            p.wait(timeout=0.02)
        except subprocess.TimeoutExpired:
            if time.monotonic() > give_up:
                pytest.fail(f"no {what} after {HANG} s")
            continue
        err = os.read(p.stderr.fileno(), 2000) if select.select([p.stderr], [], [], 5)[0] else b""
        pytest.fail(f"synth ended (exit {p.returncode}) before {what}: {err.decode(errors='replace')}")
    return got


def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
    return [int(x) for x in out]


def _past_initializer(pid: int) -> bool:
    """A pool worker that has run its initializer (atlas.worker_init), read from /proc: SIGINT ignored (its
    first step) and 0.1 s of CPU time used, which the initializer (microseconds) cannot use, a sweep chunk can."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            ignored = int(re.search(r"^SigIgn:\s*([0-9a-f]+)", fh.read(), re.MULTILINE).group(1), 16)
        with open(f"/proc/{pid}/stat") as fh:
            utime, stime = fh.read().rsplit(")", 1)[1].split()[11:13]  # fields 14 and 15, in clock ticks
    except (FileNotFoundError, ProcessLookupError):
        return False
    return bool(ignored & 1 << (signal.SIGINT - 1)) and int(utime) + int(stime) >= 0.1 * os.sysconf("SC_CLK_TCK")


def _workers_at_work(children: _Children, p) -> list[int]:
    """pidfds of all the atlas's workers (os.cpu_count(), the pool's size), once each is past its initializer.
    A pidfd is opened while its worker is alive, so it stays that process's, whatever happens to its pid."""
    n = os.cpu_count() or 1

    def ready():
        kids = _children(p.pid)
        if len(kids) != n:
            return None
        fds = []
        with contextlib.suppress(ProcessLookupError):
            for k in kids:
                fds.append(os.pidfd_open(k))
        if len(fds) == n and all(_past_initializer(k) for k in kids):
            return fds
        for fd in fds:
            os.close(fd)
        return None

    fds = _until(p, f"{n} atlas workers at work", ready)
    children.pidfds += fds
    return fds


def _all_end(pidfds: list[int]) -> bool:
    """Whether every one of these processes ends (is gone or a zombie): a wait on their pidfds, which become
    readable then; a hang gives False after HANG s."""
    give_up, left = time.monotonic() + HANG, list(pidfds)
    while left and (wait := give_up - time.monotonic()) > 0:
        ended = select.select(left, [], [], wait)[0]
        left = [fd for fd in left if fd not in ended]
    return not left


def test_ctrl_c_stops_atlas_at_once(tmp_path, synth):
    """Interrupted while every worker computes, with minutes of the sweep left: exit 130, one line, the workers
    gone, no result file. Stopping only after the sweep would run into HANG, not pass."""
    out = tmp_path / "a"
    p = synth.start(*BIG_ATLAS, "--out", out)
    workers = _workers_at_work(synth, p)
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=HANG) == 130
    assert _all_end(workers), "a worker outlived the interrupted atlas"
    assert p.stderr.read().strip() == "synth: interrupted"  # read to the end: all writers have gone
    assert list(out.iterdir()) == []  # no atlas.csv, atlas.npz or temporary file


def test_workers_die_with_a_killed_parent(tmp_path, synth):
    p = synth.start(*BIG_ATLAS, "--out", tmp_path / "a")
    workers = _workers_at_work(synth, p)
    p.kill()
    p.wait()
    assert _all_end(workers), "a worker outlived its killed parent"


def test_ctrl_c_during_design_is_one_line(tmp_path, synth):
    """A max-μ* design over three free parameters. Its --out directory is made just before solving starts, and
    the solve opens with the μ* surrogate: 11³ exact μ* values, about a second of CPU. The signal goes as soon as
    the directory is seen (within a poll of 20 ms), so it lands in the surrogate. (Later, in the IPOPT solves,
    CasADi takes the KeyboardInterrupt for a failed start, and the design goes on.)"""
    f = tmp_path / "r.toml"
    f.write_text((ROOT / "problems/design_tendon_iop.toml").read_text().replace('type = "isotropy"', 'type = "max_mu_star"')
                 .replace('actuation_torque = "0.5 N*m"',
                          'actuation_torque = "0.5 N*m"\nspring_stiffness = { min = "0 N*mm/rad", max = "50 N*mm/rad" }'))
    out = tmp_path / "out"
    p = synth.start("design", f, "--out", out)
    _until(p, "--out directory (the solve about to start)", out.is_dir)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=HANG)
    assert p.returncode == 130 and err.strip() == "synth: interrupted", (p.returncode, err)
    assert not (out / "design.json").exists() and not (out / "design.toml").exists()


@settings(max_examples=25, deadline=None)
@given(eps=st.floats(1e-7, 1e-3), psi=st.floats(-math.pi, math.pi), a=st.floats(0.005, 0.02))
def test_narrow_arc_linkages_have_a_mu_star(eps, psi, a):
    """A four-bar that closes on a sliver around θ2 − ψ = π (a + b just above l1 − c): μ* is a number."""
    from synth import Design, Finger, Linkage
    from synth.analysis.stability import mu_star

    l1, c = 0.05, 0.01
    d = Design(Finger(l1, 0.035), Linkage(a, l1 - c - a + eps * l1, c, psi))
    arcs = d.allowed_arcs()
    assert arcs and sum(b - a_ for a_, b in arcs) < 0.2
    m = mu_star(d, 40)
    assert 0.0 <= m.mu_star <= 1.0 and math.isfinite(m.closing_ejection + m.opening_ejection + m.never_settles)
