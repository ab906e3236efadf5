"""How messages name things: the nearest valid choice to a misspelt name, and an input's name (its path, or what
it is when it was given in memory)."""

from __future__ import annotations

import os


def did_you_mean(name: str, choices) -> str:
    """``"did you mean 'end_time'? "`` for the choice nearest ``name`` (difflib), or ``""`` when none is near."""
    import difflib

    near = difflib.get_close_matches(name, [str(c) for c in choices], n=1, cutoff=0.6)
    return f"did you mean {near[0]!r}? " if near else ""


def source_name(source, section: str) -> str:
    """How error messages name an input: its path, or ``<section TypeName>`` for an in-memory object."""
    return os.fspath(source) if isinstance(source, (str, os.PathLike)) else f"<{section} {type(source).__name__}>"


__all__ = ["did_you_mean", "source_name"]
