"""synth: optimal design of 2-phalanx underactuated fingers (Birglen & Gosselin).

Layout (imports run one way): errors, units, ops → finger, transmissions → statics → design
→ parameters → criteria → export → sim (MuJoCo, optional) → problem, catalogues → solvers → verify
→ synthesize → files → report, plots, atlas → cli.
"""
from .design import Design, Spring
from .finger import Finger
from .transmissions import Linkage, Tendon

__all__ = ["Design", "Finger", "Linkage", "Spring", "Tendon"]
__version__ = "0.1.0"
