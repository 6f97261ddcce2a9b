import math

import pytest

from synth import Design, Finger, Linkage, Spring, Tendon
from synth.files.finger_file import finger_toml, load_analysis
from synth.model.parameters import design_dict


@pytest.mark.parametrize("d", [
    Design(Finger(0.05, 0.035, 0.0, 1.7), Tendon(0.01, 0.0037), Spring(0.02, -0.1), 0.3),
    Design(Finger(0.05, 0.035), Linkage(0.03, 0.05, 0.01, math.radians(120), "right"), Spring(), 1.0),
])
def test_design_file_round_trip(tmp_path, d):
    p = tmp_path / "d.toml"
    p.write_text(finger_toml(d))
    back = load_analysis(p).design
    got, want = design_dict(back), design_dict(d)
    assert got.keys() == want.keys()
    for k, vb in want.items():
        if isinstance(vb, str) or vb is None:
            assert got[k] == vb, k
        else:
            assert got[k] == pytest.approx(vb, rel=1e-11), k
    assert back.transmission.kind == d.transmission.kind
    assert back.torque == pytest.approx(d.torque)


def test_written_files_follow_the_umask(tmp_path):
    """Atomic writes go through a temporary file (mkstemp: mode 0600); the result follows the umask."""
    import os

    from synth.files.output import write_text

    old = os.umask(0o022)
    try:
        p = write_text(tmp_path / "a.txt", "x")
        assert p.stat().st_mode & 0o777 == 0o644
        os.umask(0o077)
        assert write_text(tmp_path / "b.txt", "x").stat().st_mode & 0o777 == 0o600
    finally:
        os.umask(old)


def test_a_written_design_carries_the_problems_name_into_its_reports(tmp_path):
    """design.toml gets the requirements file's name (its stem, or its own `name`), which the finger file reads
    back as the report's title; a `name` that is not a one-line string is refused with the fix."""
    from synth import design, load
    from synth.exports.report import report_title
    from synth.model.errors import InputError

    res = design(load("problems/design_tendon_iop.toml"))
    (tmp_path / "design.toml").write_text(res.toml())
    back = load(tmp_path / "design.toml")
    assert back.name == "design_tendon_iop" and report_title(tmp_path / "design.toml", back.name) == "design_tendon_iop"
    named = tmp_path / "x.toml"
    named.write_text('name = "gripper, rev B"\n' + open("problems/fig5_tendon.toml").read())
    assert load(named).name == "gripper, rev B"
    assert load("problems/fig5_tendon.toml").name == "fig5_tendon"
    named.write_text("name = 3\n" + open("problems/fig5_tendon.toml").read())
    with pytest.raises(InputError, match="name = 3: must be a one-line title"):
        load(named)
