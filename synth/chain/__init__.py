"""Fingers of n ≥ 2 phalanges (README "Fingers of n phalanges"): the model, its analysis and the isotropic radii."""
