"""The docs: the generated pages are current, every public name is documented, and the code on the pages (the
README's too) runs: its Python blocks, its requirements files, and every `synth` command line parses and names
files that exist."""
import os
import re
import shlex
import subprocess
import sys

import pytest

from tests.test_cli import ROOT

PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])


def blocks(path, lang: str) -> list[str]:
    """The fenced code blocks of ``lang`` in a Markdown file, in order."""
    return re.findall(rf"```{lang}\n(.*?)```", path.read_text(), re.S)


def test_the_readme_starts_with_the_two_set_up_commands_and_is_short():
    text = (ROOT / "README.md").read_text()
    first = blocks(ROOT / "README.md", "sh")[0].splitlines()
    assert first[0].startswith("python3 -m venv .venv && .venv/bin/pip install -e . && ")
    assert first[1] == "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && .venv/bin/python -m pytest"
    assert len(text.splitlines()) <= 180, "the README is a front page: reference goes to docs/"
    assert "../shared" not in text and all("../shared" not in p.read_text() for p in PAGES)


@pytest.mark.parametrize("page", [p for p in PAGES if blocks(p, "python")], ids=lambda p: p.name)
def test_the_python_blocks_of_a_page_run(page, tmp_path, monkeypatch):
    """Each page's Python blocks run in order in one namespace (a block may use the one before), from a fresh
    directory with problems/ beside it."""
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    monkeypatch.chdir(tmp_path)
    ns = {}
    for code in blocks(page, "python"):
        exec(compile(code, str(page), "exec"), ns)


def _commands(page) -> list[list[str]]:
    out = []
    for block in blocks(page, "sh"):
        for line in block.splitlines():
            line = line.split("  #")[0].strip()
            words = shlex.split(line) if line else []
            if words and os.path.basename(words[0]) == "synth":
                out.append(words[1:])
    return out


@pytest.mark.parametrize("page", [p for p in PAGES if _commands(p)], ids=lambda p: p.name)
def test_every_command_on_a_page_parses_and_its_files_exist(page):
    from synth.app.cli import _parser

    for argv in _commands(page):
        args = _parser().parse_args(argv)  # argparse exits (code 2) on an option that does not exist
        f = getattr(args, "file", None)
        if f and f.startswith("problems/"):
            assert (ROOT / f).is_file(), f"{page.name}: synth {' '.join(argv)}: no {f}"


def test_the_getting_started_walk_through_runs(tmp_path, monkeypatch, capsys):
    """docs/getting-started.md: its requirements file designs, and each of its commands on the design succeeds."""
    from synth.app.cli import main

    page = ROOT / "docs/getting-started.md"
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    (tmp_path / "my_finger.toml").write_text(blocks(page, "toml")[0])
    monkeypatch.chdir(tmp_path)
    for argv in _commands(page):
        if argv[0] == "serve":
            continue
        assert main(argv) == 0, f"synth {' '.join(argv)}: {capsys.readouterr().err}"
    assert (tmp_path / "my_design/design.toml").is_file() and (tmp_path / "report.pdf").is_file()
    assert "DESIGN MEETS EVERY HARD REQUIREMENT" in capsys.readouterr().out


def test_the_readme_requirements_file_designs(tmp_path, capsys):
    from synth.app.cli import main

    (tmp_path / "r.toml").write_text(blocks(ROOT / "README.md", "toml")[0])
    assert main(["design", str(tmp_path / "r.toml")]) == 0, capsys.readouterr().err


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
    """docs/how-to/n-phalanges.md's example: its forces are equal (the closed-form radii make the contact isotropic),
    and the numbers its comments state are the ones it computes."""
    import re

    import numpy as np

    text = (ROOT / "docs/how-to/n-phalanges.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    ns = {}
    exec(code, ns)
    f = ns["design"].contact_forces(ns["k"], ns["theta"])
    assert np.ptp(f) < 1e-12 * f[0]
    assert f"f1 = f2 = f3 = {f[0]:.4g} N" in text
    a = ns["a"]
    assert f"{a.box.all_positive:.3g}, {a.stability.mu_star:.1f}" in text
    assert ", ".join(f"{r:.4g}" for r in ns["radii"]) in text


def _public():
    import synth

    return [n for n in synth.__all__]


@pytest.mark.parametrize("name", _public())
def test_every_public_name_has_an_example_that_runs(name, monkeypatch):
    """The API reference shows each public name with an example (its docstring's Examples section); the example
    runs from the repository's root and prints what it says."""
    import doctest
    import math

    import synth

    obj = getattr(synth, name)
    assert "Examples:" in (obj.__doc__ or ""), f"{name} has no Examples section"
    if name in ("simulate", "Simulation"):
        pytest.importorskip("mujoco")
    monkeypatch.chdir(ROOT)
    finder, runner = doctest.DocTestFinder(recurse=False), doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for test in finder.find(obj, name, globs={"synth": synth, "math": math}):
        runner.run(test)
    assert runner.failures == 0 and runner.tries > 0, f"{name}: {runner.failures} of {runner.tries} lines failed"
