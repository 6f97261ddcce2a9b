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
