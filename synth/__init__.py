"""synth: optimal design of 2-phalanx underactuated fingers (Birglen & Gosselin).

Layout (imports run one way): units, ops → finger, transmissions → statics → design → criteria
→ io → report → cli.
"""
from .design import Design, Spring
from .finger import Finger
from .transmissions import Linkage, Tendon

__all__ = ["Design", "Finger", "Linkage", "Spring", "Tendon"]
__version__ = "0.1.0"
