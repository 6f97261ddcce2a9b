import math

import matplotlib
import pytest

matplotlib.use("Agg")

from synth import Design, Finger, Linkage, Spring, Tendon


@pytest.fixture
def fig5():
    """The paper's Fig. 5/6 finger: l2/l1 = 2/3, r2/r1 = 1/3, K = 0, full range."""
    return Design(Finger(1.0, 2 / 3), Tendon(1.0, 1 / 3))


def soft_gripper(alpha=1 / 3, limits=(None, None)):
    return Design(Finger(1.0, 1.0, *limits), Tendon(1.0, alpha))


def linkage_design(spring=False, limits=(0.0, 1.7453292519943295)):  # 0..100 deg
    return Design(Finger(0.05, 0.035, *limits), Linkage(0.03, 0.05, 0.01, math.radians(120), "right"),
                  Spring(0.02, math.radians(-5)) if spring else Spring(), 0.2)
