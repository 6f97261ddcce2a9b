"""The studio's sketch (synth.sketch): one type for any n, its parts where the design puts them."""
import math

import numpy as np
import pytest

import synth
from synth.exports.sketch import BLUE, RED, Sketch, finger_sketch, force_colour
from tests.test_cli import ROOT

FILES = ["problems/fig5_tendon.toml", "problems/linkage_spring.toml", "problems/three_phalanx_tendon.toml",
         "problems/three_phalanx_linkage.toml", "problems/soft_gripper_10.toml"]


@pytest.mark.parametrize("name", FILES)
def test_one_sketch_for_any_n_puts_every_part_where_the_design_does(name):
    f = synth.load(ROOT / name)
    d = f.design
    sk = synth.sketch(f, 0)
    assert type(sk) is Sketch and sk.n == d.n and len(sk.joints) == d.n + 1
    L = 1e3 * np.array(d.finger.lengths)
    assert [math.dist(p, q) for p, q in zip(sk.joints, sk.joints[1:])] == pytest.approx(L)
    t = d.transmission
    if t.kind == "tendon":
        assert [c for c, _ in sk.pulleys] == list(sk.joints[:-1])
        assert [r for _, r in sk.pulleys] == pytest.approx(1e3 * np.array(t.radii))
    else:  # each stage: crank a from joint j - 1, coupler b, output link c to joint j
        for j, (s, (P, A, B, Q)) in enumerate(zip(t.stages, sk.stages), start=2):
            assert (P, Q) == (sk.joints[j - 2], sk.joints[j - 1])
            assert [math.dist(P, A), math.dist(A, B), math.dist(B, Q)] == pytest.approx(1e3 * np.array([s.a, s.b, s.c]))
    c = f.contacts[0]
    F = d.contact_forces(c.k, c.theta)
    assert [a.force for a in sk.forces] == pytest.approx(F, rel=1e-12)
    for i, a in enumerate(sk.forces):  # from contact k_i on phalanx i, |f_i| to one scale, in the one colour rule
        J, K = np.array(sk.joints[i]), np.array(sk.joints[i + 1])
        assert a.contact == pytest.approx(tuple(J + 1e3 * c.k[i] * (K - J) / np.linalg.norm(K - J)))
        assert math.dist(a.start, a.end) == pytest.approx(sk.scale * abs(a.force))
        assert a.colour == force_colour(a.force, a.on) and a.on == ("object" if d.n == 2 else "phalanx")
        assert f'id="force_f{i + 1}"' in sk.svg() and f'stroke="{a.colour}"' in sk.svg()


def test_a_2_phalanx_sketch_keeps_its_parts_names_and_one_of_n_numbers_them():
    two = synth.sketch(synth.load(ROOT / "problems/tendon_objects.toml"), 0).svg()
    for part in ("proximal_phalanx", "distal_phalanx", "pulley_proximal", "pulley_distal", "tendon", "object",
                 "force_f1", "force_f2"):
        assert f'id="{part}"' in two
    assert 'id="phalanx_1"' not in two and 'aria-label="the finger at theta2 = ' in two
    linkage = synth.sketch(synth.load(ROOT / "problems/linkage_spring.toml"), 0).svg()
    assert 'id="linkage"' in linkage and 'id="joint_limits"' in linkage and 'id="stage_2"' not in linkage
    n = synth.sketch(synth.load(ROOT / "problems/three_phalanx_linkage.toml"), 0).svg()
    for part in ("phalanx_1", "phalanx_2", "phalanx_3", "stage_2", "stage_3", "force_f3"):
        assert f'id="{part}"' in n
    assert 'id="proximal_phalanx"' not in n and 'aria-label="the 3-phalanx finger at joint angles ' in n


@pytest.mark.parametrize("name", ["problems/fig5_tendon.toml", "problems/three_phalanx_tendon.toml"])
@pytest.mark.parametrize("theta1", [0.0, 2.0, -2.5])
def test_the_tendon_goes_round_the_back_of_pulley_1_by_less_than_half_a_turn(name, theta1):
    f = synth.load(ROOT / name)
    c = f.contacts[0]
    sk = finger_sketch(f.design, c, theta1)
    assert sk.theta1 == theta1 and sk.theta[1:] == c.theta[1:]
    arc = np.unwrap([math.atan2(y, x) for x, y in sk.tendon[1:31]])  # the first arc, round joint 1
    assert abs(arc[-1] - arc[0]) <= math.pi


def test_the_colour_rule_of_a_force():
    assert [force_colour(f, "object") for f in (1.0, 0.0, -1.0)] == [RED, RED, BLUE]  # 2 phalanges: red pushes
    assert [force_colour(f, "phalanx") for f in (1.0, 0.0, -1.0)] == [BLUE, RED, RED]  # n: red would pull
