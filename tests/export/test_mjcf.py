"""The exported MuJoCo model, checked with MuJoCo's own kinematics and Jacobians, not with ours."""
import math

import numpy as np
import pytest

from synth import Design, Finger, Linkage, Spring, Tendon
from synth.exports.mjcf import mjcf_string
from synth.files.finger_file import load_analysis
from synth.model.finger import Contact
from tests.test_cli import ANALYSIS, ROOT

mujoco = pytest.importorskip("mujoco")


def load(design, contacts=()):
    m = mujoco.MjModel.from_xml_string(mjcf_string(design, contacts))
    return m, mujoco.MjData(m)


LINKAGES = [
    Design(Finger(0.05, 0.035, 0.0, math.radians(100)), Linkage(0.03, 0.05, 0.01, math.radians(120), "right"),
           Spring(0.02, math.radians(-5)), 0.2),
    Design(Finger(0.05, 0.035, 0.0, math.radians(90)), Linkage(0.04, 0.045, 0.012, math.radians(80), "left"), Spring(), 0.3),
]


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_every_example_loads_with_its_names(path, tmp_path):
    inp = load_analysis(path)
    f = tmp_path / "finger.xml"
    f.write_text(mjcf_string(inp.design, inp.contacts))
    m = mujoco.MjModel.from_xml_path(str(f))
    for kind, names in ((mujoco.mjtObj.mjOBJ_JOINT, ["theta1", "theta2"]), (mujoco.mjtObj.mjOBJ_GEOM, ["proximal", "distal"]),
                        (mujoco.mjtObj.mjOBJ_ACTUATOR, ["drive"])):
        for n in names:
            assert mujoco.mj_name2id(m, kind, n) >= 0, n
    assert [m.key(i).name for i in range(m.nkey)] == [f"contact_{i}" for i in range(len(inp.contacts))]
    lo, hi = m.actuator_ctrlrange[0]
    assert lo <= inp.design.torque <= hi
    j2 = m.joint("theta2")
    if inp.design.finger.limited:
        assert j2.limited[0] and np.allclose(j2.range, [inp.design.finger.theta2_min, inp.design.finger.theta2_max])
    assert j2.stiffness[0] == pytest.approx(inp.design.spring.ks)


def test_frame_and_contact_faces():
    """At θ1 = 0 the contact face of `proximal` is y = 0 from O to O1, that of `distal` the line from
    O1 at angle θ2: MuJoCo's world positions of the faces' corners."""
    d = LINKAGES[0]
    c = Contact(0.025, 0.0175, math.radians(30))
    m, data = load(d, [c])
    mujoco.mj_resetDataKeyframe(m, data, 0)
    mujoco.mj_forward(m, data)
    for name, origin, angle, length in (("proximal", (0, 0), 0.0, d.l1), ("distal", (d.l1, 0), c.theta2, d.l2)):
        g = m.geom(name).id
        R = data.geom_xmat[g].reshape(3, 3)
        half = m.geom_size[g]
        for sx in (-1, 1):  # the two corners of the +y face in the plane z = 0
            p = data.geom_xpos[g] + R @ np.array([sx * half[0], half[1], 0])
            e = np.array([math.cos(angle), math.sin(angle)])
            rel = p[:2] - origin
            assert abs(e[0] * rel[1] - e[1] * rel[0]) < 1e-12  # on the phalanx line
            assert rel @ e == pytest.approx(0 if sx < 0 else length, abs=1e-12)
    assert data.site("O1").xpos[:2] == pytest.approx([d.l1, 0], abs=1e-15)


@pytest.mark.parametrize("alpha", [0.25, 0.6])
def test_tendon_sends_Ta_and_alpha_Ta(alpha):
    d = Design(Finger(0.06, 0.04), Tendon(0.009, 0.009 * alpha), torque=0.5)
    m, data = load(d)
    data.ctrl[0] = d.torque
    mujoco.mj_forward(m, data)
    assert data.qfrc_actuator == pytest.approx([d.torque, alpha * d.torque], rel=1e-12)


@pytest.mark.parametrize("d", LINKAGES, ids=["spring", "no-spring"])
@pytest.mark.parametrize("theta2_deg", [10.0, 45.0, 80.0])
def test_linkage_loop_closes_and_transmits_minus_R(d, theta2_deg):
    """In the keyframe the connect sites coincide, and the crank torque Ta reaches (θ1, θ2) as
    (Ta, −R Ta): MuJoCo's equality Jacobian gives the loop's velocities, whose transpose maps the
    actuator force onto (θ1, θ2) (virtual work)."""
    th = math.radians(theta2_deg)
    m, data = load(d, [Contact(0.02, 0.01, th)])
    mujoco.mj_resetDataKeyframe(m, data, 0)
    data.ctrl[0] = d.torque
    mujoco.mj_forward(m, data)
    assert np.linalg.norm(data.site("B_coupler").xpos - data.site("B_output").xpos) < 1e-12
    J = np.zeros((3, m.nv))
    Jr = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, data, J, None, m.site("B_coupler").id)
    mujoco.mj_jacSite(m, data, Jr, None, m.site("B_output").id)
    G = (J - Jr)[:2]  # the loop: velocities of the two B points equal (planar rows)
    # the loop's velocities for (θ̇1, θ̇2) = e1, e2: solve G[:, 2:] (crank, coupler) = −G[:, :2]
    N = np.vstack([np.eye(2), np.linalg.solve(G[:, 2:], -G[:, :2])])
    tau = N.T @ data.qfrc_actuator
    R = float(d.R(np.array(th)))
    assert tau == pytest.approx([d.torque, -R * d.torque], rel=1e-9)


def test_spring_torque_and_reference_angles():
    """qpos is the true θ2 (joint ref = the drawn angle) and the spring gives −ks (θ2 − θ2₀)."""
    d = LINKAGES[0]
    m, data = load(d, [Contact(0.02, 0.01, math.radians(40))])
    mujoco.mj_resetDataKeyframe(m, data, 0)
    mujoco.mj_forward(m, data)
    j = m.joint("theta2")
    assert data.qpos[j.qposadr[0]] == pytest.approx(math.radians(40))
    R = data.xmat[m.body("distal_body").id].reshape(3, 3)
    assert math.atan2(R[1, 0], R[0, 0]) == pytest.approx(math.radians(40), abs=1e-12)
    assert data.qfrc_spring[j.dofadr[0]] == pytest.approx(-0.02 * (math.radians(40) + math.radians(5)), rel=1e-12)


def test_default_pose_already_closes_the_loop():
    m, data = load(LINKAGES[1])
    mujoco.mj_forward(m, data)  # qpos0: no keyframe
    assert np.linalg.norm(data.site("B_coupler").xpos - data.site("B_output").xpos) < 1e-12


def test_several_arcs_cannot_be_one_joint_range():
    from synth.model.errors import InputError

    d = Design(Finger(0.05, 0.035), Linkage(0.05, 0.005, 0.01, 0.0))  # closes where 45 <= |OB| <= 55 mm
    assert len(d.allowed_arcs()) == 2
    with pytest.raises(InputError, match="several separate arcs"):
        mjcf_string(d)


def test_objects_and_palm_are_in_the_model():
    """Each [[objects]] cylinder is a geom at its centre with its radius, the palm plate's top face is the palm
    line, and at its keyframe object_i (the finger wrapped around it, θ1 ≠ 0) MuJoCo finds it tangent to both
    phalanges (its own distance query, not our closed form)."""
    inp = load_analysis(ROOT / "problems/tendon_objects.toml")
    assert inp.objects and inp.palm is not None
    m = mujoco.MjModel.from_xml_string(mjcf_string(inp.design, inp.contacts, inp.objects, inp.palm))
    d = mujoco.MjData(m)
    palm = m.geom("palm")
    assert m.geom_pos[palm.id][1] + m.geom_size[palm.id][1] == pytest.approx(inp.palm, abs=1e-12)
    assert m.geom_contype[palm.id] == 0 and m.geom_conaffinity[palm.id] == 0
    for i, o in enumerate(inp.objects):
        g = m.geom(f"object_{i}")
        assert tuple(m.geom_pos[g.id][:2]) == pytest.approx((o.x, o.y), abs=1e-12)
        assert m.geom_size[g.id][0] == pytest.approx(o.diameter / 2, abs=1e-12)
        mujoco.mj_resetDataKeyframe(m, d, m.key(f"object_{i}").id)
        mujoco.mj_forward(m, d)
        for ph in ("proximal", "distal"):
            gap = mujoco.mj_geomDistance(m, d, m.geom(ph).id, g.id, 0.01, None)
            assert abs(gap) < 1e-9 * inp.design.l1, (i, ph, gap)


def test_no_objects_no_palm_by_default():
    inp = load_analysis(ROOT / "problems/tendon_objects.toml")
    m = mujoco.MjModel.from_xml_string(mjcf_string(inp.design, inp.contacts))
    names = {m.geom(i).name for i in range(m.ngeom)}
    assert "palm" not in names and not any(n.startswith("object_") for n in names)


def test_an_n_phalanx_cylinder_is_in_the_model(tmp_path):
    """A 3-phalanx file's cylinder contact is a geom that every phalanx touches (their collision bits), and at its
    keyframe object_0 MuJoCo finds it tangent to all three phalanges (its own distance query); the contact
    keyframe of the same wrap is the same pose."""
    text = (ROOT / "problems/three_phalanx_linkage.toml").read_text().split("[[contacts]]")[0]
    p = tmp_path / "f.toml"
    p.write_text(text + '[[contacts]]\ndiameter = "44 mm"\ncenter = ["27 mm", "23 mm"]\n')
    inp = load_analysis(p)
    assert len(inp.objects) == 1 and inp.design.n == 3
    m = mujoco.MjModel.from_xml_string(mjcf_string(inp.design, inp.contacts, inp.objects, inp.palm))
    d = mujoco.MjData(m)
    g = m.geom("object_0")
    assert tuple(m.geom_pos[g.id][:2]) == pytest.approx((0.027, 0.023), abs=1e-12)
    assert np.allclose(m.key("object_0").qpos, m.key("contact_0").qpos, atol=1e-12, rtol=0)
    mujoco.mj_resetDataKeyframe(m, d, m.key("object_0").id)
    mujoco.mj_forward(m, d)
    assert np.linalg.norm(d.site("B2_coupler").xpos - d.site("B2_output").xpos) < 1e-12  # the loops are closed
    assert np.linalg.norm(d.site("B3_coupler").xpos - d.site("B3_output").xpos) < 1e-12
    for i in (1, 2, 3):
        ph = m.geom(f"phalanx{i}")
        touches = (m.geom_contype[ph.id] & m.geom_conaffinity[g.id]) or (m.geom_contype[g.id] & m.geom_conaffinity[ph.id])
        assert touches, i
        gap = mujoco.mj_geomDistance(m, d, ph.id, g.id, 0.01, None)
        assert abs(gap) < 1e-9 * inp.design.l1, (i, gap)


def test_the_last_four_bar_of_a_cascade_bounds_its_joint():
    """Stage n of a cascade closes on θ_n alone: where |a − b| ≤ |OB| ≤ a + b, |OB|² = l² + c² + 2 l c cos(θ − ψ)
    (sampled here, not the model's arcs). Joint n's range in the model is that one arc, TOGGLE_MARGIN inside
    its toggles; joint 2 (whose stage depends on θ3 too) has no range."""
    from synth.exports.mjcf import TOGGLE_MARGIN
    from synth.model.transmissions import FourBar

    L = (0.05, 0.04, 0.03)
    last = FourBar(0.025, 0.02, 0.01, math.radians(-150), "right")  # closes where |OB| <= 45 mm
    d = Design(Finger(lengths=L), Linkage(stages=[FourBar(0.03, 0.045, 0.012, math.radians(110), "right"), last]),
               torque=0.3)
    th = np.linspace(-math.pi, math.pi, 2_000_001)
    OB = np.sqrt(L[1] ** 2 + last.c ** 2 + 2 * L[1] * last.c * np.cos(th - last.psi))
    closes = th[(OB >= abs(last.a - last.b)) & (OB <= last.a + last.b)]
    assert 0 < len(closes) < len(th) - 2 and np.all(np.diff(closes) < 1e-5)  # one arc inside (-pi, pi)
    m = mujoco.MjModel.from_xml_string(mjcf_string(d))
    j3, j2 = m.joint("theta3"), m.joint("theta2")
    assert j3.limited[0] and not j2.limited[0]
    assert j3.range == pytest.approx([closes[0] + TOGGLE_MARGIN, closes[-1] - TOGGLE_MARGIN], abs=1e-5)
