"""Imports between synth's packages run one way: model → analysis → synthesis → files, exports, sim,
plots → app. Checked on the source (every import, at the top or inside a function)."""
import ast

from tests.test_cli import ROOT

LAYERS = [
    ("model", ["synth.model", "synth.version"]),
    ("analysis", ["synth.analysis"]),
    ("synthesis", ["synth.synthesis"]),
    ("files, exports, sim, plots", ["synth.files", "synth.exports", "synth.sim", "synth.plots"]),
    ("app", ["synth.app", "synth"]),
]


def _modules() -> dict:
    out = {}
    for p in (ROOT / "synth").rglob("*.py"):
        parts = p.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def _imports(mods: dict) -> set[tuple[str, str]]:
    """(importer, imported) over every import statement, resolved to modules of synth."""
    edges = set()
    for m, p in mods.items():
        pkg = m if p.name == "__init__.py" else m.rsplit(".", 1)[0]
        for n in ast.walk(ast.parse(p.read_text())):
            if isinstance(n, ast.ImportFrom):
                base = pkg.split(".")[: len(pkg.split(".")) - n.level + 1] if n.level else []
                target = ".".join(base + ([n.module] if n.module else []))
                names = [f"{target}.{a.name}" for a in n.names]  # a module, or an attribute of `target`
            elif isinstance(n, ast.Import):
                names = [a.name for a in n.names]
            else:
                continue
            for t in names:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t.startswith("synth") and t != m:
                    edges.add((m, t))
    return edges


def _layer(m: str) -> int:
    found = [(i, len(pre)) for i, (_, pres) in enumerate(LAYERS) for pre in pres if m == pre or m.startswith(pre + ".")]
    assert found, f"{m} is in no layer: add it to LAYERS (and to the README's layout)"
    return max(found, key=lambda f: f[1])[0]


def test_every_module_has_a_layer_and_imports_run_one_way():
    mods = _modules()
    up = sorted((m, t) for m, t in _imports(mods) if _layer(t) > _layer(m))
    assert not up, [f"{m} ({LAYERS[_layer(m)][0]}) imports {t} ({LAYERS[_layer(t)][0]})" for m, t in up]


def test_the_checker_sees_an_upward_import(tmp_path):
    """The check itself: a relative import from the model into synthesis is resolved and caught."""
    mods = {"synth.model.design": tmp_path / "design.py", "synth.synthesis.synthesize": tmp_path / "synthesize.py"}
    mods["synth.model.design"].write_text("def f():\n    from ..synthesis.synthesize import synthesize\n")
    mods["synth.synthesis.synthesize"].write_text("")
    edges = _imports(mods)
    assert ("synth.model.design", "synth.synthesis.synthesize") in edges and _layer("synth.synthesis.synthesize") > _layer("synth.model.design")
