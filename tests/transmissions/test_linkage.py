import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from synth.model.errors import CannotAssemble
from synth.model.finger import in_arcs
from synth.model.ops import CASADI
from synth.model.transmissions import Linkage
from synth.model.transmissions.linkage import assemblable_arcs, closure, h_eq4, h_intersection, transmission_ratio

lengths = st.floats(0.2, 2.0)
linkages = st.builds(Linkage, lengths, lengths, lengths, st.floats(0, 2 * math.pi), st.sampled_from(["left", "right"]))


@settings(max_examples=200)
@given(lk=linkages, l1=lengths, th=st.floats(-math.pi, math.pi))
def test_h_eq4_equals_line_intersection(lk, l1, th):
    cl = closure(th, l1, lk.a, lk.b, lk.c, lk.psi, lk.sigma)
    assume(cl.disc > 1e-6 and abs(cl.By - cl.Ay) > 1e-3)
    h1, h2 = h_intersection(cl, l1), h_eq4(cl, th, lk.c, lk.psi)
    assert math.isclose(h1, h2, rel_tol=1e-8, abs_tol=1e-9)
    R = transmission_ratio(cl, l1)
    assume(abs(h1 + l1) > 1e-3)
    assert math.isclose(R, -h1 / (h1 + l1), rel_tol=1e-7, abs_tol=1e-9)


@settings(max_examples=200)
@given(lk=linkages, l1=lengths, th=st.floats(-math.pi, math.pi))
def test_loop_closes_on_the_named_side(lk, l1, th):
    cl = closure(th, l1, lk.a, lk.b, lk.c, lk.psi, lk.sigma)
    assume(cl.disc > 1e-9)
    assert math.isclose(math.hypot(cl.Ax, cl.Ay), lk.a, rel_tol=1e-9)
    assert math.isclose(math.hypot(cl.Bx - cl.Ax, cl.By - cl.Ay), lk.b, rel_tol=1e-9)
    assert math.isclose(math.hypot(cl.Bx - l1, cl.By), lk.c, rel_tol=1e-9)
    side = cl.Bx * cl.Ay - cl.By * cl.Ax  # cross(B, A): > 0 means A left of O→B
    assert math.copysign(1, side) == lk.sigma


@settings(max_examples=100, deadline=None)
@given(lk=linkages, l1=lengths, th=st.floats(-math.pi, math.pi))
def test_R_is_minus_crank_rate(lk, l1, th):
    """Virtual work: dθa/dθ2 = −R, by central finite differences of the solved loop."""
    eps = 1e-6
    t = np.array([th - eps, th, th + eps])
    s = lk.state(t, l1)
    assume(s.assembles.all())
    cl = closure(t, l1, lk.a, lk.b, lk.c, lk.psi, lk.sigma)
    assume(cl.disc.min() > 1e-4)
    phi = np.unwrap(s.crank_angle)
    dphi = (phi[2] - phi[0]) / (2 * eps)
    assert math.isclose(-s.R[1], dphi, rel_tol=1e-5, abs_tol=1e-6)


def test_parallelogram_has_unit_ratio():
    """a = c, b = l1, crank parallel to the output link: both turn together, R = −1."""
    lk = Linkage(0.3, 1.0, 0.3, 0.4, "right")
    th = np.linspace(-3, 3, 13)
    s = lk.state(th, 1.0)
    A = np.stack([0.3 * np.cos(th - 0.4), 0.3 * np.sin(th - 0.4)])  # the parallelogram branch
    on_branch = np.isclose(np.cos(s.crank_angle), A[0] / 0.3) & np.isclose(np.sin(s.crank_angle), A[1] / 0.3)
    assert on_branch.any()
    assert np.allclose(s.R[on_branch], -1.0)


@settings(max_examples=200)
@given(lk=linkages, l1=lengths)
def test_assemblable_arcs_match_sampling(lk, l1):
    th = np.linspace(-math.pi, math.pi, 2001)
    cl = closure(th, l1, lk.a, lk.b, lk.c, lk.psi, lk.sigma)
    arcs = assemblable_arcs(l1, lk.a, lk.b, lk.c, lk.psi)
    inside = in_arcs(th, arcs) if arcs != [] else np.zeros(th.shape, bool)
    clear = np.abs(cl.disc) > 1e-6  # away from the arc ends
    assert np.array_equal(inside[clear], (cl.disc >= 0)[clear])


def test_cannot_assemble_is_defined_not_nan():
    lk = Linkage(0.01, 0.01, 0.3, 0.0, "left")  # |OB| >= 0.7 > a + b everywhere
    s = lk.state(np.linspace(-3, 3, 7), 1.0)
    assert not s.assembles.any()
    assert np.all(np.isfinite(s.R)) and np.all(np.isfinite(s.crank_angle))
    assert assemblable_arcs(1.0, 0.01, 0.01, 0.3, 0.0) == []
    with pytest.raises(CannotAssemble, match="cannot assemble"):
        lk.R(0.5, 1.0)


@given(lk=linkages, l1=lengths, th=st.floats(-math.pi, math.pi))
def test_numpy_and_casadi_closure_agree(lk, l1, th):
    cl = closure(th, l1, lk.a, lk.b, lk.c, lk.psi, lk.sigma)
    assume(cl.disc > 1e-6)
    x = ca.SX.sym("x", 6)
    ccl = closure(x[0], x[1], x[2], x[3], x[4], x[5], lk.sigma, CASADI)
    f = ca.Function("f", [x], [transmission_ratio(ccl, x[1])])
    assert math.isclose(float(f([th, l1, lk.a, lk.b, lk.c, lk.psi])), transmission_ratio(cl, l1), rel_tol=1e-9,
                        abs_tol=1e-9)
