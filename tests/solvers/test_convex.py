import math

import pytest

from synth.synthesis.requirements import Contact, Fixed, Free, Requirements
from synth.synthesis.solvers import convex
from synth.synthesis.solvers.nlp import NLPSpec, ipopt
from synth.synthesis.verify import verify

TARGETS = (Contact(0.03, 0.02, 0.8), Contact(0.02, 0.03, 1.2), Contact(0.045, 0.012, 0.3),
           Contact(0.025, 0.025, 0.1))


def req(norm="max", force_min=0.4, force_max=20.0, cef=True):
    params = {"proximal_length": Fixed(0.06), "distal_length": Fixed(0.04), "proximal_pulley_radius": Fixed(0.009),
              "pulley_ratio": Free(0.05, 0.9), "spring_stiffness": Free(0.0, 0.05),
              "spring_neutral_angle": Fixed(-0.1), "actuation_torque": Fixed(0.3)}
    return Requirements("tendon", params, TARGETS, theta2_limits=(0.0, math.pi / 2), force_min=force_min,
                        force_max=force_max, closing_ejection_free=cef, objective="best_isotropy", norm=norm, grid=41)


@pytest.mark.parametrize("norm", ["max", "sum_squares"])
def test_convex_matches_nlp(norm):
    r = req(norm)
    assert convex.applicable(r)
    c = convex.solve(r)
    n = ipopt(r, NLPSpec("isotropy_max" if norm == "max" else "isotropy_sum_squares", exact_isotropy=False)).solve()
    assert c.success and n.success
    assert c.objective == pytest.approx(n.objective, rel=1e-5, abs=1e-8)
    assert verify(r, c.x).ok and verify(r, n.x).ok
    assert c.objective <= n.objective + 1e-7  # the convex optimum is global
    loose = convex.solve(req(norm, force_min=0.0))
    assert loose.objective < c.objective - 1e-3  # the force bound is active: it costs isotropy

