"""Transmissions: each gives R(θ2), the ratio in τ = (Ta, −R·Ta + T2) (paper eq. 3)."""
from typing import Literal

from .linkage import Linkage
from .tendon import Tendon

TransmissionKind = Literal["tendon", "linkage"]  # Tendon.kind, Linkage.kind, Requirements.transmission
AssemblyMode = Literal["left", "right"]  # the side of the directed line O→B on which A lies

__all__ = ["AssemblyMode", "Linkage", "Tendon", "TransmissionKind"]
