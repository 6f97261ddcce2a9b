"""Transmissions: each gives R(θ2), the ratio in τ = (Ta, −R·Ta + T2) (paper eq. 3)."""
from .linkage import Linkage
from .tendon import Tendon

__all__ = ["Linkage", "Tendon"]
