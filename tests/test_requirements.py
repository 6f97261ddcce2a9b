"""Requirements made in Python are checked as a requirements file is, with the same fields and messages."""
import math

import pytest

from synth.model.errors import InputError
from synth.synthesis.requirements import Contact, Fixed, Free, Requirements, Tie
from synth.synthesis.synthesize import synthesize
from tests.test_cli import ROOT, run

TARGET = (Contact(0.03, 0.02, math.radians(45)),)


def tendon(**params):
    base = {"proximal_length": Fixed(0.05), "distal_length": Fixed(0.03)}
    return Requirements("tendon", {**base, **params}, TARGET)


@pytest.mark.parametrize("params, field, words", [
    ({"distal_length": Free(0.08, 0.02)}, "parameters.distal_length.min", "is not below"),
    ({"distal_length": Fixed(-0.02)}, "parameters.distal_length", "must be > 0"),
    ({"distal_length": Free(-0.01, 0.04)}, "parameters.distal_length.min", "must be > 0"),
    ({"distal_lenght": Fixed(0.03)}, "parameters.distal_lenght", "did you mean 'distal_length'"),
    ({"crank_length": Fixed(0.03)}, "parameters.crank_length", "not a parameter of a tendon finger"),
    ({"pulley_ratio": Free(0.1, 0.5), "distal_pulley_radius": Fixed(0.003)}, "parameters.distal_pulley_radius",
     "contradicts"),
    ({"spring_stiffness": Fixed(-1.0)}, "parameters.spring_stiffness", "must be >= 0"),
    ({"distal_length": Tie("output_angle")}, "parameters.distal_length.same_as", "not tied"),
    ({"distal_length": Free(0.01, 0.04, start=0.05)}, "parameters.distal_length.start", "outside"),
])
def test_bad_parameters_raise_input_error(params, field, words):
    with pytest.raises(InputError, match=words) as e:
        tendon(**params)
    assert e.value.field == field and isinstance(e.value, ValueError)


def test_missing_and_contradictory_requirements():
    with pytest.raises(InputError, match="is missing") as e:
        Requirements("linkage", {"proximal_length": Fixed(0.05), "distal_length": Fixed(0.03)}, TARGET)
    assert e.value.field == "parameters.crank_length"
    with pytest.raises(InputError) as e:
        Requirements("tendon", {"proximal_length": Fixed(0.05), "distal_length": Fixed(0.03)}, TARGET,
                     force_min=5.0, force_max=2.0)
    assert e.value.field == "forces.min"
    with pytest.raises(InputError) as e:
        Requirements("tendon", {"proximal_length": Fixed(0.05), "distal_length": Fixed(0.03)}, ())
    assert e.value.field == "targets"
    with pytest.raises(InputError) as e:
        Requirements("tendon", {"proximal_length": Fixed(0.05), "distal_length": Fixed(0.03)}, TARGET,
                     theta2_limits=(1.0, 0.5))
    assert e.value.field.startswith("finger.theta2")


def test_defaults_are_filled_in_as_for_a_file():
    """No torque, spring or r1: Ta = 1 N·m, no spring, r1 = 10 mm, a free ratio in [0.01, 0.99] (was KeyError 'Ta')."""
    req = tendon()
    assert req.params["actuation_torque"] == Fixed(1.0) and req.params["spring_stiffness"] == Fixed(0.0)
    assert req.params["proximal_pulley_radius"] == Fixed(0.01) and req.params["pulley_ratio"] == Free(0.01, 0.99)
    out = synthesize(req)
    assert out.success
    d = req.design(out.result.x)
    f1, f2 = (float(x) for x in d.forces(*TARGET[0].data()))
    assert d.torque == 1.0 and f1 == pytest.approx(f2, rel=1e-6)  # the paper's IOP: f1 = f2 at the target


def test_file_and_python_name_the_same_field(tmp_path, capsys):
    text = (ROOT / "problems/design_tendon_iop.toml").read_text()
    old = 'distal_length = { min = "20 mm", max = "80 mm" }'
    assert old in text
    bad = tmp_path / "r.toml"
    bad.write_text(text.replace(old, 'distal_length = { min = "80 mm", max = "20 mm" }'))
    rc, _, err = run(capsys, "design", bad)
    assert rc == 2 and "parameters.distal_length.min" in err and "is not below parameters.distal_length.max" in err
    with pytest.raises(InputError, match=r"is not below parameters\.distal_length\.max") as e:
        tendon(distal_length=Free(0.08, 0.02))
    assert e.value.field == "parameters.distal_length.min"


@pytest.mark.parametrize("make, field, words", [
    (lambda: tendon_t(Contact(0.03, 0.02, 45.0)), "targets[0].theta2", "math.radians"),
    (lambda: tendon(proximal_length=Fixed(50.0)), "parameters.proximal_length", "did you mean 0.05"),
    (lambda: tendon(actuation_torque=Fixed(5e6)), "parameters.actuation_torque", "outside the range"),
    (lambda: tendon_t(Contact(float("nan"), 0.02, 0.5)), "targets[0].k1", "finite"),
])
def test_python_values_get_the_unit_checks_of_files(make, field, words):
    """Degrees for radians, millimetres for metres, absurd magnitudes: refused as a file would refuse them."""
    with pytest.raises(InputError, match=words) as e:
        make()
    assert e.value.field == field


def tendon_t(target):
    return Requirements("tendon", {"proximal_length": Fixed(0.05), "distal_length": Fixed(0.03)}, (target,))
