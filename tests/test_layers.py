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


def _private_imports(mods: dict) -> list[str]:
    """``from <a synth module> import _name``: a private name taken from another module."""
    out = []
    for m, p in mods.items():
        pkg = m if p.name == "__init__.py" else m.rsplit(".", 1)[0]
        for n in ast.walk(ast.parse(p.read_text())):
            if isinstance(n, ast.ImportFrom):
                base = pkg.split(".")[: len(pkg.split(".")) - n.level + 1] if n.level else []
                target = ".".join(base + ([n.module] if n.module else []))
                if target.startswith("synth"):
                    out += [f"{m} imports {a.name} from {target}" for a in n.names
                            if a.name.startswith("_") and not a.name.startswith("__")]
    return out


def _cycles(edges) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each an import cycle."""
    graph: dict[str, set[str]] = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set())
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in list(graph):
        if v not in index:
            visit(v)
    return out


def test_no_folder_spans_layers_and_no_cycle_inside_a_layer():
    """Every module of a folder of synth/ lies in that folder's layer; no two modules import each other, directly or
    round a cycle (the package roots, which only gather names, aside)."""
    mods = _modules()
    for folder in {m.split(".")[1] for m in mods if m.count(".") >= 2}:
        layers = {LAYERS[_layer(m)][0] for m in mods if m.startswith(f"synth.{folder}.") or m == f"synth.{folder}"}
        assert len(layers) == 1, f"synth/{folder}/ spans the layers {sorted(layers)}"
    roots = {m for m, p in mods.items() if p.name == "__init__.py"}
    edges = {(a, b) for a, b in _imports(mods) if a not in roots and b not in roots}
    assert not _cycles(edges), _cycles(edges)


def test_no_module_imports_a_private_name_of_another():
    assert not _private_imports(_modules()), _private_imports(_modules())


def test_the_checkers_see_a_cycle_and_a_private_import(tmp_path):
    mods = {"synth.files.a": tmp_path / "a.py", "synth.files.b": tmp_path / "b.py"}
    mods["synth.files.a"].write_text("from .b import _helper\n")
    mods["synth.files.b"].write_text("def f():\n    from . import a\n")
    assert _cycles(_imports(mods)) == [["synth.files.a", "synth.files.b"]]
    assert _private_imports(mods) == ["synth.files.a imports _helper from synth.files.b"]
