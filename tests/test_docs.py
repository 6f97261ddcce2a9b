"""The docs that are generated from the code are current."""
import subprocess
import sys

from tests.test_cli import ROOT


def test_cli_reference_is_current():
    r = subprocess.run([sys.executable, str(ROOT / "docs/cli_reference.py")], capture_output=True, text=True,
                       check=True, cwd=ROOT)
    assert r.stdout == (ROOT / "docs/cli.md").read_text(), "run: python docs/cli_reference.py > docs/cli.md"


def test_reference_names_every_public_name():
    """docs/reference.md documents each name synth exports, and each has a docstring."""
    import synth

    text = (ROOT / "docs/reference.md").read_text()
    for name in synth.__all__:
        obj = getattr(synth, name)
        assert f".{name}\n" in text, f"{name} is missing from docs/reference.md"
        assert obj.__doc__ and not obj.__doc__.startswith(f"{name}("), f"{name} has no docstring"


def test_the_n_phalanx_page_example_runs_and_says_what_it_prints():
    """docs/chain.md's example: its forces are equal (the closed-form radii make the contact isotropic), and the
    numbers its comments state are the ones it computes."""
    import re

    import numpy as np

    text = (ROOT / "docs/chain.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    ns = {}
    exec(code, ns)
    f = ns["design"].contact_forces(ns["k"], ns["theta"])
    assert np.ptp(f) < 1e-12 * f[0]
    assert f"f1 = f2 = f3 = {f[0]:.4g} N" in text
    a = ns["a"]
    assert f"{a.box.all_positive:.3g}, {a.stability.mu_star:.1f}" in text
    assert ", ".join(f"{r:.4g}" for r in ns["radii"]) in text
