import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from synth import Design, Finger, Spring, Tendon
from synth.analysis.ejection import ejection_report, equilibrium_curve, tendon_closing_ejection_free
from tests.conftest import linkage_design


def test_equilibrium_curve_is_where_f1_vanishes():
    for d in (Design(Finger(1.0, 0.8, -1, 2), Tendon(1.0, 0.4), Spring(0.1, 0.3)), linkage_design(spring=True)):
        th, e = equilibrium_curve(d, 201)
        on = np.isfinite(e) & (e > 0)
        assert on.any()
        f1, f2 = d.forces(0.5 * d.l1, e[on], th[on])
        assert np.allclose(f1 * e[on], 0, atol=1e-9 * d.torque)


def test_tendon_equilibrium_closed_form():
    """No spring: e(θ2) = α l1 cos θ2 / (1 − α) (docs/conventions.md)."""
    d = Design(Finger(1.0, 2 / 3), Tendon(1.0, 1 / 3))
    th, e = equilibrium_curve(d, 101)
    assert np.allclose(e, 0.5 * np.cos(th))


@given(alpha=st.floats(0.02, 0.98), l2=st.floats(0.1, 3.0))
def test_closing_ejection_closed_form_matches_general(alpha, l2):
    """Eq. (19) and the two-step rule: free iff l2 > α l1/(1 − α), when θ2 = 0 is reachable."""
    bound = alpha / (1 - alpha)
    if abs(l2 - bound) < 1e-6:
        return
    d = Design(Finger(1.0, l2), Tendon(1.0, alpha))
    assert ejection_report(d).closing_ejection_free == tendon_closing_ejection_free(1.0, l2, alpha)
    assert math.isclose(ejection_report(d).equilibrium_curve_max, bound, rel_tol=1e-6)


def test_limits_shrink_the_equilibrium_max():
    """With θ2 ≥ 60°, max e = α l1 cos 60° / (1 − α): a shorter l2 is closing-ejection free."""
    d = Design(Finger(1.0, 0.3, math.radians(60), math.radians(90)), Tendon(1.0, 0.5))
    r = ejection_report(d)
    assert math.isclose(r.equilibrium_curve_max, 0.5, rel_tol=1e-9)
    assert not r.closing_ejection_free
    d = Design(Finger(1.0, 0.6, math.radians(60), math.radians(90)), Tendon(1.0, 0.5))
    assert ejection_report(d).closing_ejection_free and ejection_report(d).opening_ejection_prevented_by_limit
