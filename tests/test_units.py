"""Our unit table against pint's, and the strict grammar (nothing is evaluated)."""
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from synth.model import units
from synth.model.errors import InputError

pint = pytest.importorskip("pint")
UREG = pint.UnitRegistry()
PINT_NAME = {"um": "micrometer", "µm": "micrometer", "μm": "micrometer", "°": "degree", "Nm": "N*m", "Nmm": "N*mm",
             "mNm": "mN*m", "m3": "m**3"}
SI = {"length": "m", "angle": "rad", "torque": "N*m", "stiffness": "N*m/rad", "force": "N", "density": "kg/m**3"}


@pytest.mark.parametrize("kind,unit", [(k, u) for k, t in units.UNITS.items() for u in t])
def test_factor_matches_pint(kind, unit):
    name = unit
    for short, long in PINT_NAME.items():
        name = name.replace(short, long) if "/" in name else (long if name == short else name)
    assert units.parse(f"1 {unit}", kind, "f") == pytest.approx(UREG.Quantity(1, name).to(SI[kind]).magnitude,
                                                               rel=1e-15)


@given(x=st.floats(1e-3, 99.0), unit=st.sampled_from(["mm", "m", "cm"]))
def test_numbers_as_written(x, unit):
    assert units.parse(f"{x!r} {unit}", "length", "f") == pytest.approx(x * units.UNITS["length"][unit], rel=1e-15)


@pytest.mark.parametrize("text", ["mm", "50", "10**400 mm", "9**9**9 mm", "2*3 mm", "50 count", "50 deg deg",
                                  "nan mm", "inf mm", "5_0 mm", "0x10 mm", "50 mm\x00", "５０ mm", "1e400 mm",
                                  "5e-324 m", "200 m", "1e-7 m", "(50) mm", "50 mm + 1 mm"])
def test_refused(text):
    with pytest.raises(InputError):
        units.parse(text, "length", "f")


def test_angle_and_torque_ranges():
    assert units.parse("720 deg", "angle", "f") == pytest.approx(4 * math.pi)
    with pytest.raises(InputError, match="720 deg"):
        units.parse("721 deg", "angle", "f")
    with pytest.raises(InputError):
        units.parse("1e5 N*m", "torque", "f")
    assert units.parse("0 N*mm/rad", "stiffness", "f") == 0
