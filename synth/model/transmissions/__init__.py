"""Transmissions: each gives T's first row c = (1, c_2, …, c_n), the coefficients in τ_i = c_i Ta + T_i (for two
phalanges c_2 = −R, paper eq. 3)."""
from typing import Literal

from .linkage import FourBar, Linkage
from .tendon import Tendon

TransmissionKind = Literal["tendon", "linkage"]  # Tendon.kind, Linkage.kind, Requirements.transmission
AssemblyMode = Literal["left", "right"]  # the side of the directed line O→B on which A lies

__all__ = ["AssemblyMode", "FourBar", "Linkage", "Tendon", "TransmissionKind"]
