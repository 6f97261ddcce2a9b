"""Imports between synth's modules run one way: model → analysis → synthesis → files, export, sim,
report, plots → app. Checked on the source (every import, at the top or inside a function)."""
import ast

from tests.test_cli import ROOT

LAYERS = [
    ("model", ["synth.errors", "synth.units", "synth.ops", "synth.finger", "synth.transmissions", "synth.statics",
               "synth.design", "synth.parameters", "synth.chain", "synth.chain.model"]),
    ("analysis", ["synth.criteria", "synth.analysis", "synth.chain.analysis"]),
    ("synthesis", ["synth.chain.synthesis", "synth.chain.robust", "synth.problem", "synth.solvers", "synth.verify", "synth.tolerance", "synth.precision", "synth.robust", "synth.synthesize",
                   "synth.pareto", "synth.atlas"]),
    ("files, export, sim, report, plots", ["synth.files", "synth.catalogues", "synth.export", "synth.sim",
                                           "synth.report", "synth.plots"]),
    ("app", ["synth.api", "synth.cli", "synth.serve", "synth"]),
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
    mods = {"synth.design": tmp_path / "design.py", "synth.synthesize": tmp_path / "synthesize.py"}
    mods["synth.design"].write_text("def f():\n    from .synthesize import synthesize\n")
    mods["synth.synthesize"].write_text("")
    edges = _imports(mods)
    assert ("synth.design", "synth.synthesize") in edges and _layer("synth.synthesize") > _layer("synth.design")
