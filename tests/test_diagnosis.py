"""The infeasibility diagnosis in a few phase-one solves (synth/synthesis/diagnosis.py) against the straightforward
deletion filter it replaces (synthesize._deletion_filter: a new multi-start NLP for every test), as the oracle: the
same conflict, the same message (best achievable values and blocking bounds), the same closest design."""
import itertools
import re
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import synth.synthesis.synthesize as S
from synth.files.requirements_file import load_requirements
from synth.synthesis.diagnosis import DiagnosisNLP, Filter, deletion_filter
from synth.synthesis.solvers.nlp import robust_extra
from tests.test_cli import ROOT
from tests.test_design_cli import CONFLICT

SPRING = """[transmission]
type = "tendon"
[parameters]
proximal_length = "50 mm"
distal_length = "35 mm"
proximal_pulley_radius = "10 mm"
pulley_ratio = { min = 0.1, max = 0.5 }
spring_stiffness = "2000 N*mm/rad"
spring_neutral_angle = "0 deg"
actuation_torque = "0.5 N*m"
[finger]
theta2_min = "0 deg"
theta2_max = "110 deg"
[[targets]]
diameter = "30 mm"
center = ["30 mm", "22 mm"]
[objective]
type = "best_isotropy"
"""


def _plain_filter(present, infeasible):
    """The deletion filter as written in synthesize._deletion_filter, on an oracle ``infeasible(set)``."""
    conflict = list(present)
    for blk in list(present):
        rest = [b for b in conflict if b != blk]
        if rest and infeasible(rest):
            conflict = rest
    return conflict


@settings(max_examples=300, deadline=None)
@given(n=st.integers(1, 9), data=st.data())
def test_the_reordered_filter_is_the_deletion_filter(n, data):
    """On any monotone oracle (a set is infeasible iff it holds one of some random minimal conflicts), the filter with
    its tests from the shortest tail keeps exactly the blocks the plain filter keeps, and asks at most one question
    answered "infeasible" per block it keeps, plus one."""
    present = [f"b{i}" for i in range(n)]
    conflicts = data.draw(st.lists(st.sets(st.sampled_from(present), min_size=1), max_size=4))
    asked = []

    def infeasible(keep):
        got = any(c <= set(keep) for c in conflicts)
        asked.append(got)
        return got

    want = _plain_filter(present, lambda keep: any(c <= set(keep) for c in conflicts))
    got = deletion_filter(present, infeasible)
    assert got == want
    assert sum(asked) <= len(got) + 1


def test_the_reordered_filter_on_every_pair_of_conflicts():
    """Exhaustively for 5 blocks and up to two conflicts of up to 3 blocks: the same conflict as the plain filter."""
    present = [f"b{i}" for i in range(5)]
    sets = [set(c) for k in (1, 2, 3) for c in itertools.combinations(present, k)]
    for a, b in itertools.combinations_with_replacement(sets, 2):
        def oracle(keep, a=a, b=b):
            return a <= set(keep) or b <= set(keep)
        assert deletion_filter(present, oracle) == _plain_filter(present, oracle), (a, b)


class _KnownNLP:
    """A stand-in for DiagnosisNLP on a monotone oracle (infeasible iff the set holds one of ``conflicts``), with
    some feasible sets already met by known points (``met``); it counts the phase-one tests."""

    def __init__(self, present, conflicts, met):
        self.present, self.conflicts, self.met = present, conflicts, [set(m) for m in met]
        self.proofs = self.finds = 0

    def pool(self):
        pass

    def certified(self, keep):
        return any(set(keep) <= m for m in self.met)

    def elastic(self, keep, k):
        if any(c <= set(keep) for c in self.conflicts):
            self.proofs += 1
            return None
        self.finds += 1
        self.met.append(set(keep))  # a point meets exactly the set asked
        return object()


@settings(max_examples=300, deadline=None)
@given(n=st.integers(1, 8), data=st.data())
def test_the_guessed_conflict_is_the_deletion_filters(n, data):
    """Filter.conflict on a monotone oracle with some points known: the plain filter's conflict; and when every
    feasible set is met by a known point, exactly one phase one (the proof of the guess: every set the filter
    finds infeasible holds it), or none if every block can be met together."""
    present = [f"b{i}" for i in range(n)]
    conflicts = data.draw(st.lists(st.sets(st.sampled_from(present), min_size=1), max_size=3))

    def oracle(keep):
        return any(c <= set(keep) for c in conflicts)

    want = _plain_filter(present, oracle)
    feasible_sets = [m for k in range(n + 1) for m in itertools.combinations(present, k) if not oracle(m)]
    some = data.draw(st.lists(st.sampled_from(feasible_sets), max_size=5))
    nlp = _KnownNLP(present, conflicts, some)
    flt = Filter(nlp, 8)
    assert flt.conflict() == want
    assert flt.none_feasible() == oracle(present)
    nlp = _KnownNLP(present, conflicts, feasible_sets)  # every feasible set met by a known point
    flt = Filter(nlp, 8)
    assert flt.conflict() == want and flt.none_feasible() == oracle(present)
    assert nlp.finds == 0 and nlp.proofs == (1 if oracle(present) else 0)


def _req(tmp_path, text, name="r.toml"):
    p = tmp_path / name
    p.write_text(text)
    return load_requirements(p)


CASES = {
    "force beyond the actuator": lambda: (ROOT / "problems/design_infeasible.toml").read_text(),
    "forces against closing-ejection": lambda: CONFLICT,
    "a spring too strong to close": lambda: SPRING,
    "a band no four-bar keeps": lambda: (ROOT / "problems/design_linkage_iop.toml").read_text()
    + '\n[build]\nmin_transmission_angle = "70 deg"\n',
}


@pytest.mark.parametrize("case", list(CASES))
def test_phase_one_gives_the_deletion_filters_answer(tmp_path, case):
    """Each infeasible set: the same block, message and closest design from both diagnoses."""
    req = _req(tmp_path, CASES[case]())
    extra = robust_extra(req)
    fast = S._diagnose(req, extra, "elastic")
    slow = S._diagnose(req, extra, "deletion")
    assert fast[0] == slow[0] and fast[1] == slow[1]
    assert (fast[2] is None) == (slow[2] is None)
    if fast[2] is not None:
        lo, hi = req.bounds()
        assert np.allclose(fast[2].x, slow[2].x, atol=1e-6 * np.max(hi - lo))
        assert fast[2].epigraph == pytest.approx(slow[2].epigraph, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("case", ["a band no four-bar keeps", "forces against closing-ejection"])
def test_a_feasibility_test_cut_short_returns_a_design_that_meets_the_set(tmp_path, case):
    """Each feasible answer of a phase one (a start that meets the set, or the first iterate of a solve that does)
    is a design that the requirement set's own NLP (synth.synthesis.solvers.nlp, without the diagnosis's slacks)
    finds within tolerance on every block kept."""
    from synth.synthesis.solvers.nlp import NLPSpec, ipopt

    req = _req(tmp_path, CASES[case]())
    extra = robust_extra(req)
    present = S._present(req, extra)
    nlp = DiagnosisNLP(req, extra, present)
    sets = [[b] for b in present] + [present[:k] for k in range(2, len(present) + 1)]
    found = 0
    for keep in sets:
        x = nlp.elastic(keep, req.starts)
        if x is None:
            continue
        found += 1
        spec = NLPSpec("feasible", exact_isotropy=False, drop=tuple(b for b in present if b not in keep),
                       extra={k: v for k, v in extra.items() if k in keep})
        viol = ipopt(req, spec).problem.violations(x)
        assert set(keep) <= set(viol) and all(viol[b] <= 1e-6 for b in keep), (keep, viol)
    assert found >= len(present)  # each block alone can be met, and the test saw it


def test_a_cut_short_main_solve_gives_the_same_outcome(tmp_path, monkeypatch):
    """synthesize: the main multi-start stops once the filter proves the set infeasible; the outcome (success,
    message, reported design) is the one of the full multi-start followed by the deletion filter."""
    req = _req(tmp_path, CASES["a band no four-bar keeps"]())
    fast = S.synthesize(req)
    monkeypatch.setattr(S, "DIAGNOSIS", "deletion")
    slow = S.synthesize(req)
    assert not fast.success and not slow.success
    assert fast.message == slow.message
    assert np.allclose(fast.result.x, slow.result.x, rtol=1e-6)
    assert any(a.solver == "casadi-ipopt" and a.starts < req.starts for a in fast.attempts)  # cut short
    assert all(a.starts == req.starts for a in slow.attempts if a.solver == "casadi-ipopt")


def test_a_feasible_set_is_solved_as_before(tmp_path, monkeypatch):
    """A feasible requirement set never meets the phase one: the same design, the same number of starts."""
    req = _req(tmp_path, (ROOT / "problems/design_linkage_iop.toml").read_text())
    fast = S.synthesize(req)
    monkeypatch.setattr(S, "DIAGNOSIS", "deletion")
    slow = S.synthesize(req)
    assert fast.success and slow.success
    assert np.array_equal(fast.result.x, slow.result.x)
    assert [a.starts for a in fast.attempts] == [a.starts for a in slow.attempts]


@pytest.mark.slow  # the deletion filter takes about a minute here
def test_the_clearance_file_gets_the_deletion_filters_answer(monkeypatch):
    """Issue 33's clearance file (benchmarks/data/clearance_infeasible.toml): the same message through synthesize,
    naming clearance.palm against closing.drive with the best achievable clearance and the bounds that block it."""
    req = load_requirements(ROOT / "benchmarks/data/clearance_infeasible.toml")
    fast = S.synthesize(req)
    monkeypatch.setattr(S, "DIAGNOSIS", "deletion")
    slow = S.synthesize(replace(req))
    assert not fast.success and fast.message == slow.message
    assert fast.message.startswith("clearance.palm: cannot hold together with closing.drive")
    # one account of the palm: the best achievable is the depth the analysis finds (the NLP rows said -1.241 mm beside
    # 1.26 mm below), and the palm lower by that depth plus the 1 mm clearance clears it
    b = re.search(r"the best achievable is -([0-9.]+) mm \(the coupler goes ([0-9.]+) mm below the palm, ([0-9.]+) mm "
                  r"short of the 1 mm clearance.*the palm ([0-9.]+) mm lower", fast.message)
    assert b and float(b[1]) == pytest.approx(float(b[2]), abs=0.005), fast.message
    assert float(b[3]) == pytest.approx(float(b[2]) + 1.0, abs=0.005) and float(b[4]) >= float(b[3]) - 0.005
    assert np.allclose(fast.result.x, slow.result.x, rtol=1e-6)


@pytest.mark.parametrize("limits", [[(0.0, 1.5), (0.0, 1.5)], [(0.0, 1.0), None, (0.2, 0.9)], [None], [(0.1, 1.0)]])
@pytest.mark.parametrize("points", [100_000, 36, 7])
def test_range_grid_is_the_product_of_the_axes(limits, points):
    """The joint-range grid built by numpy (verify checks a cascade on 10^5 configurations of it) is exactly
    itertools.product over the axes, in its order, with θ1 = 0."""
    from synth.model.finger import FREE_RANGE, range_grid

    per = max(2, int(round(points ** (1 / len(limits)))))
    axes = [np.linspace(*(lim or FREE_RANGE), per) for lim in limits]
    want = np.column_stack([np.zeros(per ** len(limits)), np.array(list(itertools.product(*axes)))])
    got = range_grid(limits, points)
    assert got.shape == want.shape and np.array_equal(got, want)


@pytest.mark.slow
def test_the_fuzz_case_with_the_palm_at_the_base_exits_1(capsys):
    """tests/data/fuzz_palm_at_base.toml (found by test_fuzz_many, which it made time out): exit 1, naming the palm's
    clearance against the drive, with the best achievable clearance."""
    from tests.test_cli import run

    rc, out, err = run(capsys, "design", ROOT / "tests/data/fuzz_palm_at_base.toml")
    assert rc == 1 and err.count("\n") == 1, err
    assert "clearance.palm: cannot hold together with closing.drive" in err and "best achievable is" in err


@pytest.mark.slow  # each diagnosis of a cascade takes 10-20 s
def test_a_cascade_whose_forces_cannot_be_that_small_gets_the_deletion_filters_answer(tmp_path, monkeypatch):
    """problems/three_phalanx_linkage_design.toml with forces.max = 0.2 N: both diagnoses name forces.max with the
    same best value and bounds. (With one slack per requirement, phase one missed designs that drive the range from
    the filter's starts and blamed closing.drive instead: this case is why each row has its own slack.)"""
    text = (ROOT / "problems/three_phalanx_linkage_design.toml").read_text()
    assert '[forces]\nmin = "1 N"' in text
    req = _req(tmp_path, text.replace('[forces]\nmin = "1 N"', '[forces]\nmax = "0.2 N"'))
    fast = S.synthesize(req)
    monkeypatch.setattr(S, "DIAGNOSIS", "deletion")
    slow = S.synthesize(req)
    assert not fast.success and fast.message == slow.message and fast.message.startswith("forces.max")
