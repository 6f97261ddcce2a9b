"""Criteria of a design: isotropy (eqs. 13–16), ejection (eq. 19), stability μ* (eqs. 17–18)."""
