"""Every script in examples/ runs as a user would run it, and does what it says."""
import subprocess
import sys

import pytest

from tests.test_cli import ROOT

EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(script, tmp_path):
    r = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True, text=True, cwd=tmp_path,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    assert "success: True" in r.stdout
    assert (tmp_path / "finger.png").stat().st_size > 1000 and (tmp_path / "finger.xml").read_text().startswith("<mujoco")
    line = next(s for s in r.stdout.splitlines() if s.startswith("f1 = "))
    f1, f2 = float(line.split()[2]), float(line.split()[6])
    assert f1 == pytest.approx(f2, rel=1e-4)  # the design is isotropic at its target, as required
