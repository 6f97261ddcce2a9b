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


def _length(path) -> float:
    return float(sum(math.dist(p, q) for p, q in zip(path, path[1:])))


@pytest.mark.parametrize("name", ["problems/fig5_tendon.toml", "problems/three_phalanx_tendon.toml",
                                  "problems/soft_gripper_10.toml"])
@pytest.mark.parametrize("theta1", [0.0, 0.6, -0.4])
def test_the_tendon_is_drawn_as_built_its_length_shortening_by_r_theta(name, theta1):
    """The drawn tendon runs as the parts route it: up the base at x = -r1, over each pulley's top (pi - theta_i of
    it), and behind each contact face (y < 0 in the phalanx's frame) between the pulleys; so flexing shortens it by
    sum r_i theta_i (the model's tendon excursion), and it never crosses to the object's side of a phalanx."""
    f = synth.load(ROOT / name)
    c = f.contacts[0]
    sk, straight = finger_sketch(f.design, c, theta1), finger_sketch(f.design, None, 0.0)
    r = 1e3 * np.array(f.design.transmission.radii)
    th = np.r_[theta1, c.theta[1:]]
    assert _length(straight.tendon) - _length(sk.tendon) == pytest.approx(float(r @ th), abs=2e-3 * float(r.sum()))
    assert sk.tendon[0][0] == pytest.approx(-r[0]) and sk.tendon[0][1] < 0  # from below the base, at x = -r1
    J = np.array(sk.joints)
    for p in sk.tendon[1:]:  # past the base, every point off a pulley lies behind the face of its phalanx
        if min(math.dist(p, q) - rr for q, rr in zip(J[:-1], r)) > 1e-6:
            i = min(range(sk.n), key=lambda k: _dist_to_segment(p, J[k], J[k + 1]))
            e = (J[i + 1] - J[i]) / np.linalg.norm(J[i + 1] - J[i])
            assert e[0] * (p[1] - J[i][1]) - e[1] * (p[0] - J[i][0]) < 0, (i, p)


def _dist_to_segment(p, a, b) -> float:
    t = np.clip(np.dot(np.subtract(p, a), b - a) / np.dot(b - a, b - a), 0, 1)
    return float(np.linalg.norm(np.subtract(p, a + t * (b - a))))


TENDON_FILES = [p for p in sorted((ROOT / "problems").glob("*.toml")) if "[parameters]" not in p.read_text()
                and synth.load(p).design.transmission.kind == "tendon"]


@pytest.mark.parametrize("path", TENDON_FILES, ids=lambda p: p.name)
def test_the_drawn_tendon_never_enters_an_object(path):
    """At every contact of every tendon finger in problems/, the tendon's path (the sketch's, which the figures and
    the studio draw) keeps out of the object the finger holds there."""
    f = synth.load(path)
    held = 0
    for i in range(len(f.contacts)):
        sk = synth.sketch(f, i)
        if sk.obj is None:
            continue
        held += 1
        c, rho = np.array(sk.obj[0]), sk.obj[1]
        pts = np.array(sk.tendon)
        near = min(_dist_to_segment(c, p, q) for p, q in zip(pts, pts[1:]))
        assert near >= rho, (i, near, rho)
        assert 'id="tendon"' in sk.svg()
    if "[[objects]]" in path.read_text():
        assert held, "no contact drew its object"


def test_the_colour_rule_of_a_force():
    assert [force_colour(f, "object") for f in (1.0, 0.0, -1.0)] == [RED, RED, BLUE]  # 2 phalanges: red pushes
    assert [force_colour(f, "phalanx") for f in (1.0, 0.0, -1.0)] == [BLUE, RED, RED]  # n: red would pull


@pytest.mark.parametrize("name,want", [("problems/linkage_spring.toml", {2: ("spring", "ks = 20 N·mm/rad")}),
                                       ("problems/three_phalanx_tendon.toml", {3: ("spring_3", "ks3 = 2 N·mm/rad")}),
                                       ("problems/fig5_tendon.toml", {})])
def test_a_torsion_spring_is_sketched_as_a_coil_at_its_joint_labelled_with_ks(name, want):
    """Each spring of the file (ks as the file gives it) is a coil round its joint, in the SVG with its label, and in
    the matplotlib figure of two phalanges; a finger without one has none."""
    from synth.plots.figures import finger_figure

    f = synth.load(ROOT / name)
    sk = synth.sketch(f, 0)
    assert {j for j, *_ in sk.springs} == set(want)
    svg = sk.svg()
    for j, pts, _, at in sk.springs:
        r = [math.dist(p, sk.joints[j - 1]) for p in pts]
        assert 0 < min(r) and max(r) < 0.1 * 1e3 * sum(f.design.finger.lengths)
        part, text = want[j]
        assert f'id="{part}"' in svg and f">{text}</text>" in svg
        J = np.array(sk.joints)
        for a, b in zip(J, J[1:]):  # the label clear of every phalanx
            assert _dist_to_segment(at, a, b) > 0.02 * 1e3 * sum(f.design.finger.lengths)
    if f.design.n == 2:
        fig = finger_figure(f.design, f.contacts[0])
        drawn = {a.get_gid(): a for a in fig.findobj() if a.get_gid()}
        assert ("spring" in drawn) == bool(want)
        if want:
            assert drawn["spring_label"].get_text() == want[2][1]
