"""synth: optimal design of 2-phalanx underactuated fingers (Birglen & Gosselin).

The public API (see docs/python.md):
- functions: :func:`load`, :func:`loads`, :func:`to_toml`, :func:`with_parameters`, :func:`analyze`,
  :func:`forces_vs_theta2`, :func:`sketch`, :func:`report_pdf`, :func:`design`, :func:`robust`, :func:`pareto`, :func:`atlas`, :func:`simulate`,
  :func:`export`;
- model types: :class:`Design`, :class:`Finger`, :class:`Tendon`, :class:`Linkage`, :class:`Spring`;
- requirements: :class:`Requirements`, :class:`Free`, :class:`Fixed`, :class:`Tie`, :class:`ContactTarget`,
  :class:`CylinderTarget`;
- :class:`InputError` (a ValueError) for bad input, with the message the CLI prints.

The functions load on first use (they bring in the solvers), so ``import synth`` stays light.
Layers (imports run one way, tests/test_layers.py): model (units, finger, transmissions, statics, design)
→ analysis (criteria, analysis) → synthesis (problem, solvers, tolerance, verify, robust, synthesize,
pareto, atlas) → files, catalogues, export, sim, report, plots → app (api, cli, serve).
"""
from .design import Design, Spring
from .errors import InputError
from .finger import Finger
from .problem import ContactTarget, CylinderTarget, Fixed, Free, Requirements, Tie
from .transmissions import Linkage, Tendon

# `from .design import ...` above bound the submodule synth.design as an attribute; the public names
# `design` and `export` are functions (the submodules stay importable through sys.modules).
del design  # noqa: F821

_API = ("load", "loads", "to_toml", "with_parameters", "analyze", "forces_vs_theta2", "sketch", "report_pdf", "design",
        "simulate", "export", "robust", "pareto", "atlas", "Analysis", "DesignResult",
        "Simulation", "RobustResult", "ParetoFront", "Atlas")

__all__ = ["ContactTarget", "CylinderTarget", "Design", "Finger", "Fixed", "Free", "InputError", "Linkage",
           "Requirements", "Spring", "Tendon", "Tie", *_API]
__version__ = "0.1.0"


def __getattr__(name: str):
    if name in _API:
        from . import (
            api,  # loading it binds the subpackage synth.export here: the function replaces it
        )

        globals().update({n: getattr(api, n) for n in _API})
        return globals()[name]
    raise AttributeError(f"module 'synth' has no attribute {name!r}")
