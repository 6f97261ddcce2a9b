"""synth: optimal design of underactuated fingers of n ≥ 2 phalanges (Birglen & Gosselin).

The public API (see docs/python.md):
- functions: `load`, `loads`, `to_toml`, `with_parameters`, `analyze`,
  `forces_along`, `forces_vs_theta2`, `sketch`, `report_pdf`, `design`,
  `robust`, `pareto`, `atlas`, `simulate`, `export`, `parts_layout`;
- model types: `Design`, `Finger`, `Tendon`, `Linkage`, `Spring`;
- requirements: `Requirements`, `Free`, `Fixed`, `Tie`, `Contact` (a
  `synth.model.finger.Contact`), `Cylinder` (a `synth.model.finger.Cylinder`);
- `InputError` (a ValueError) for bad input, with the message the CLI prints.

The functions load on first use (they bring in the solvers), so ``import synth`` stays light.
Layers (imports run one way, tests/test_layers.py): model → analysis → synthesis → files → exports, plots, sim
→ app (api, cli, serve).
"""
from .model.design import Design, Spring
from .model.errors import InputError
from .model.finger import Contact, Cylinder, Finger
from .model.transmissions import Linkage, Tendon
from .synthesis.requirements import Fixed, Free, Requirements, Tie
from .version import __version__ as __version__

_API = ("load", "loads", "to_toml", "with_parameters", "analyze", "forces_along", "forces_vs_theta2", "sketch",
        "report_pdf", "design",
        "simulate", "export", "parts_layout", "robust", "pareto", "atlas", "Analysis", "DesignResult",
        "Simulation", "RobustResult", "ParetoFront", "Atlas")

__all__ = ["Contact", "Cylinder", "Design", "Finger", "Fixed", "Free", "InputError", "Linkage",
           "Requirements", "Spring", "Tendon", "Tie", *_API]


def __getattr__(name: str):
    if name in _API:
        from .app import api

        globals().update({n: getattr(api, n) for n in _API})
        return globals()[name]
    raise AttributeError(f"module 'synth' has no attribute {name!r}")
