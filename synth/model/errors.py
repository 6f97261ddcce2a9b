"""Errors a person can act on. Each names the field, the value and the fix.

The CLI maps `InputError` (and its children) to exit code 2; an infeasible requirement set is an
answer (a result with ``success`` false, exit code 1), not an exception. `CapReached` (exit code 1) is a run
that would pass one of the caps of `synth.model.limits` before its work starts.
"""
from __future__ import annotations

import reprlib

_SHORT = reprlib.Repr()
_SHORT.maxstring, _SHORT.maxother, _SHORT.maxlevel, _SHORT.maxlist, _SHORT.maxdict = 60, 60, 2, 4, 4


class SynthError(Exception):
    """Root of every error `synth` raises on purpose."""


class InputError(SynthError, ValueError):
    """Bad input: a field has a value that cannot be used.

    ``field`` is the dotted path as the user wrote it (``finger.distal_length``).

    Examples:
        >>> try:
        ...     synth.Spring(-0.01, 0.0)                    # a negative stiffness [N·m/rad]
        ... except synth.InputError as e:
        ...     print(isinstance(e, ValueError), e.field)
        True spring.stiffness
    """

    def __init__(self, field: str, value, problem: str, fix: str = ""):
        self.field, self.value, self.problem, self.fix = field, value, problem, fix
        field = field if len(field) <= 120 else field[:100] + "..."
        msg = f"{field}: {problem}" if value is None else f"{field} = {_SHORT.repr(value)}: {problem}"  # None: absent
        super().__init__(msg + (f"; {fix}" if fix else ""))


class CannotAssemble(InputError):
    """A four-bar linkage that does not close where it is asked to."""


class CatalogueError(InputError):
    """A catalogue file with a bad row or column."""


class CapReached(Exception):
    """A valid request whose cost passes one of the caps of :mod:`synth.model.limits`, refused before the work starts
    (a catalogue search: when it meets its cap). Not a :class:`SynthError`: nothing that skips one bad design may
    swallow it.

    ``cap`` is the constant's name (e.g. ``ROBUST_CELLS``), ``value`` the cost this run would have, ``limit`` the cap.
    """

    def __init__(self, cap: str, value, limit, what: str, fix: str = ""):
        self.cap, self.value, self.limit, self.what, self.fix = cap, value, limit, what, fix
        super().__init__(f"{what} would be {value:,}, over the cap {cap} = {limit:,}" + (f"; {fix}" if fix else ""))
