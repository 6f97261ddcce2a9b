import math

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from synth.model.finger import cylinder_contact, intersect_arcs


@given(cx=st.floats(0.0, 0.08), cy=st.floats(0.005, 0.08), rho=st.floats(0.002, 0.04), l1=st.floats(0.02, 0.1))
def test_cylinder_contact_is_tangent_to_both_phalanges(cx, cy, rho, l1):
    assume(math.hypot(cx, cy) > rho * 1.01)
    k1, k2, th2, th1 = cylinder_contact(cx, cy, rho, l1)
    assume(0 < k1 < l1)
    C = np.array([cx, cy])
    e1 = np.array([math.cos(th1), math.sin(th1)])
    n1 = np.array([-e1[1], e1[0]])  # flexion side of the proximal phalanx
    assert np.allclose(C - rho * n1, k1 * e1, atol=1e-12)  # touches phalanx 1 at k1
    e2 = np.array([math.cos(th1 + th2), math.sin(th1 + th2)])
    n2 = np.array([-e2[1], e2[0]])
    assert np.allclose(C - rho * n2, l1 * e1 + k2 * e2, atol=1e-12)  # and phalanx 2 at k2
    assert 0 < th2 < math.pi


def test_wrapping_limits():
    """Large objects flatten the finger (θ2 → 0), small ones fold it (θ2 → π)."""
    assert cylinder_contact(0.03, 10.0, 9.99, 0.05)[2] < 0.01
    assert cylinder_contact(0.04, 1e-5, 1e-5, 0.05)[2] > 3.1  # tan(θ2/2) = k2/ρ = 1000


def test_arc_intersection_wraps():
    arcs = intersect_arcs([(3.0, 3.0 + 1.0)], [(-math.pi, 0.0)])  # 3..4 rad meets -π..-2.28
    assert len(arcs) == 1 and math.isclose(arcs[0][0], -math.pi) and math.isclose(arcs[0][1], 4.0 - 2 * math.pi)
