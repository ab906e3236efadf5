"""Uncertain scene parameters: distributions, and seeded samples per ensemble member.

A distribution is a tuple ``(kind, *numbers)`` in the parameter's own unit:

- ``("normal", mean, sd)`` or ``("normal", mean, sd, lo, hi)`` (truncated to ``[lo, hi]`` by resampling);
- ``("uniform", lo, hi)``;
- ``("lognormal", median, sigma)`` (``sigma`` of the natural log);
- ``("triangular", lo, mode, hi)``.

Member ``m``'s values come from ``numpy.random.SeedSequence(seed, spawn_key=(m,))``, parameters drawn in sorted
name order. So a member's sample depends only on ``(seed, m)`` and the distributions — not on the worker, on the
order scenarios run in, nor on the placement: every placement sees the same members (common random numbers),
which is what makes a comparison between placements fair at a small member count.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..common.errors import HazardInputError

_ARITY = {"normal": (2, 4), "uniform": (2,), "lognormal": (2,), "triangular": (3,)}


def check_distributions(parameters: Mapping[str, tuple], source: str = "parameters") -> dict[str, tuple]:
    """Validate ``{name: (kind, *numbers)}``; return it with floats. Raises :class:`HazardInputError`."""
    out = {}
    for name, dist in parameters.items():
        if not isinstance(dist, (tuple, list)) or not dist or dist[0] not in _ARITY:
            head = dist[0] if isinstance(dist, (tuple, list)) and dist else None
            raise HazardInputError(source, name, f"unknown distribution {head!r}" if isinstance(head, str)
                                   else f"distribution {dist!r} is not (kind, numbers...)",
                                   f"use one of {sorted(_ARITY)}: on the command line KEY=KIND:NUMBERS, e.g. "
                                   f"{name}=normal:30:2 (mean, sd) or {name}=uniform:24:36; in Python "
                                   "('normal', 30.0, 2.0)")
        kind, nums = dist[0], dist[1:]
        if len(nums) not in _ARITY[kind]:
            raise HazardInputError(source, name, f"{kind} takes {' or '.join(map(str, _ARITY[kind]))} numbers, "
                                   f"got {len(nums)}", "see hazard.studies.sampling for the forms")
        try:
            nums = tuple(float(v) for v in nums)
        except (TypeError, ValueError):
            raise HazardInputError(source, name, f"non-numeric value in {dist!r}", "give numbers") from None
        if not all(np.isfinite(nums)):
            raise HazardInputError(source, name, f"non-finite value in {dist!r}", "give finite numbers")
        bad = ((kind == "normal" and nums[1] < 0) or (kind == "lognormal" and (nums[0] <= 0 or nums[1] < 0))
               or (kind == "uniform" and nums[1] < nums[0])
               or (kind == "triangular" and not nums[0] <= nums[1] <= nums[2])
               or (kind == "normal" and len(nums) == 4 and not nums[2] < nums[3]))
        if bad:
            raise HazardInputError(source, name, f"inconsistent {kind} distribution {dist!r}",
                                   "check the order (normal: mean, sd[, lo, hi]; uniform: lo, hi; "
                                   "lognormal: median > 0, sigma; triangular: lo <= mode <= hi)")
        out[name] = (kind, *nums)
    return out


def parse_distribution(text: str, source: str = "--param") -> tuple[str, tuple]:
    """Parse ``"name=kind:a:b[:c:d]"`` (the command line form) into ``(name, (kind, a, b, ...))``."""
    if "=" not in text:
        raise HazardInputError(source, text, "is not name=kind:numbers", "e.g. friction_angle=normal:30:2")
    name, spec = text.split("=", 1)
    parts = spec.split(":")
    try:
        dist = (parts[0], *(float(p) for p in parts[1:]))
    except ValueError:
        raise HazardInputError(source, name, f"non-numeric value in {spec!r}", "e.g. friction_angle=normal:30:2") \
            from None
    return name.strip(), check_distributions({name.strip(): dist}, source)[name.strip()]


def sample_member(parameters: Mapping[str, tuple], member: int, seed: int = 0) -> dict[str, float]:
    """The values of member ``member`` (0, 1, ...) for each parameter; deterministic in ``(seed, member)``."""
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(member),)))
    return {name: _draw(rng, parameters[name]) for name in sorted(parameters)}


def _draw(rng: np.random.Generator, dist: tuple) -> float:
    kind, *p = dist
    if kind == "normal":
        if len(p) == 4:
            # Truncation by resampling keeps the draw exact for the generator's stream; give up after many tries
            # only if the window holds almost no probability (then clip, which the bounds permit).
            for _ in range(10_000):
                v = rng.normal(p[0], p[1])
                if p[2] <= v <= p[3]:
                    return float(v)
            return float(np.clip(p[0], p[2], p[3]))
        return float(rng.normal(p[0], p[1]))
    if kind == "uniform":
        return float(rng.uniform(p[0], p[1]))
    if kind == "lognormal":
        return float(p[0] * np.exp(rng.normal(0.0, p[1])))
    return float(rng.triangular(p[0], p[1], p[2]) if p[0] < p[2] else p[0])


__all__ = ["check_distributions", "parse_distribution", "sample_member"]
