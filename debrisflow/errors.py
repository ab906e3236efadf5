"""Exceptions of the toolkit.

``InputError`` is raised before any kernel runs, and its message names the parameter, the value and the allowed
range; the command line maps it to exit code 2. ``SolverError`` reports a failure during a run (non-finite state),
with where and when in simulated time; exit code 1.
"""

from __future__ import annotations


class DebrisflowError(Exception):
    """Base class of every error the toolkit raises on purpose."""


class InputError(DebrisflowError, ValueError):
    """A parameter or an input array is invalid; the message says which and what is allowed."""


class SolverError(DebrisflowError, RuntimeError):
    """The time integration failed (non-finite values, runaway step count)."""


def check_finite_positive(name: str, value: float, *, allow_zero: bool = False, allow_inf: bool = False) -> float:
    """Return ``float(value)`` after checking it is a number, not NaN, and positive (or zero if allowed)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if v != v:
        raise InputError(f"{name} is NaN; give a finite value")
    if v == float("inf") and not allow_inf:
        raise InputError(f"{name} is infinite; give a finite value")
    if allow_zero:
        if v < 0:
            raise InputError(f"{name} must be >= 0, got {v}")
    elif v <= 0:
        raise InputError(f"{name} must be > 0, got {v}")
    return v
