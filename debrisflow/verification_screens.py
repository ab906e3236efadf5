"""The runs of the ``screen_consolidation`` verification case (``debrisflow verify``): pore-pressure columns over a
semi-permeable screen (docs/model.md §6, :mod:`debrisflow.robin`).

The case itself, which judges these numbers, is :mod:`debrisflow.verification`'s ``case_screen_consolidation``
(its resolutions in ``verification.LADDERS``, its tolerances in ``verification.TOLERANCES``):

- a static column of height ``H`` drained at the top over a screen of Biot number ``Bi = C H / k`` toward the
  atmospheric outlet, from the liquefied linear release profile: the profile against the series solution
  (:func:`debrisflow.references.semipermeable_consolidation`) at three times, and the fluid volume per plan area
  that left through the screen (the step-averaged basal flux summed over the steps) against the series' own;
- the two limits: a conductance so large (``Bi = 1e14``) that the column must be the drained screen's, and so small
  (``Bi = 1e-14``) that it must be the impermeable bed's, to round-off; and the same two limits through a whole
  two-phase run over a screen (the seed's chapter-4 dam break, short): the final nodes of a run over a screen of
  huge conductance against the ideal screen's, and of a run over a screen of tiny conductance against the run with
  no screen.

This module does not import :mod:`debrisflow.verification` (that module imports this one).
"""

from __future__ import annotations

import math

import numpy as np

from . import porepressure as pp
from . import references as ref

G = 9.81
RHO_W = 1000.0
RHO_SUB = 0.6 * 1650.0  # ρ' (kg/m³) of a mixture of porosity 0.4, ρs = 2650
HEIGHT = 2.0  # m
CV = 1e-3  # m²/s: H²/cv = 4000 s
K = 1e-6  # m/s, the column's hydraulic conductivity
BIOT = 2.0
"""The screen's Biot number ``C H / k`` in the series case: screen and column of comparable resistance."""
TIMES = (0.05, 0.2, 1.0)
"""The time factors ``Tv = cv t / H²`` at which the profile is compared."""
STEP = 10.0
"""Steps, in explicit stability limits of the column (the exponential scheme is exact in time for a static one)."""
LIMIT_BIOT = (1e14, 1e-14)


def _column(points: int, conductance: float, drained: bool, scheme: int):
    dp = np.zeros((1, points))
    h = np.full(1, HEIGHT)
    pp.initial_columns(dp, h, RHO_SUB, G, np.ones(1))
    load = pp.ColumnLoad(h, np.zeros(1), np.full(1, CV), np.full(1, RHO_SUB), h.copy(), np.full(1, K),
                         np.zeros(1), np.full(1, drained), np.full(1, conductance))
    return dp, load


def column_run(points: int, *, biot: float | None, drained: bool = True, scheme: int = pp.EXPONENTIAL,
               times=TIMES, step: float = STEP):
    """A static column of ``points`` over a screen of Biot number ``biot`` (``None``: the ideal, drained screen;
    ``drained`` False: no screen). Returns ``(profiles at times, volume per plan area drained by the last time
    (m), steps)``."""
    conductance = math.inf if biot is None else biot * K / HEIGHT
    dp, load = _column(points, conductance, drained, scheme)
    base, mean, flux = np.zeros(1), np.zeros(1), np.zeros(1)
    work = pp.column_work(1, points)
    basis, eig = pp.column_operators(points)
    dt = step * float(pp.explicit_limit(HEIGHT, CV, points))
    t, steps, drained_volume, out = 0.0, 0, 0.0, []
    for tv in times:
        t_end = tv * HEIGHT * HEIGHT / CV
        while t < t_end * (1 - 1e-12):
            h = min(dt, t_end - t)
            pp.step_columns(dp, 1, h, G, RHO_W, load, (base, mean, flux), work, (basis, eig, scheme))
            drained_volume += flux[0] * h
            t += h
            steps += 1
        out.append(dp[0].copy())
    return out, drained_volume, steps


def series_errors(points: int):
    """The column over a screen of ``Bi = BIOT`` against the series: ``(max |Δp - series| / P0 over the profile and
    TIMES, |drained volume - series'| / series', steps)``."""
    profiles, volume, steps = column_run(points, biot=BIOT)
    zeta = pp.zeta_nodes(points)
    p0, outlet = RHO_SUB * G * HEIGHT, -RHO_W * G * HEIGHT
    err = max(float(np.max(np.abs(u - ref.semipermeable_consolidation(zeta, tv, biot=BIOT, initial=p0,
                                                                        outlet=outlet)))) / p0
              for u, tv in zip(profiles, TIMES, strict=True))
    exact = ref.semipermeable_drained_volume(TIMES[-1], biot=BIOT, initial=p0, outlet=outlet, height=HEIGHT,
                                             cv=CV, conductivity=K, unit_weight=RHO_W * G)
    return err, abs(volume - exact) / exact, steps


def limit_errors(points: int):
    """The two limits on the column: ``(max |Δp(Bi = 1e14) - Δp(drained)| / P0, max |Δp(Bi = 1e-14) -
    Δp(impermeable)| / P0, steps)`` over TIMES."""
    p0 = RHO_SUB * G * HEIGHT
    ideal, _, s1 = column_run(points, biot=None)
    wide, _, s2 = column_run(points, biot=LIMIT_BIOT[0])
    closed, _, s3 = column_run(points, biot=None, drained=False)
    tight, _, s4 = column_run(points, biot=LIMIT_BIOT[1])
    e_open = max(float(np.max(np.abs(a - b))) for a, b in zip(wide, ideal, strict=True)) / p0
    e_closed = max(float(np.max(np.abs(a - b))) for a, b in zip(tight, closed, strict=True)) / p0
    return e_open, e_closed, s1 + s2 + s3 + s4


RUN_CONDUCTANCE = (1e16, 1e-16)
"""The screen conductances (1/s) of the two limit runs: ``Bi = C h / k`` ≥ 1e13 and ≤ 1e-13 over the nodes of the
chapter-4 run (k ≈ 0.09 m/s at VT = 1 m/s; heights 1 mm to 10 m)."""


def run_limit_errors(points: int, run):
    """The two limits through whole runs: ``run(screen_drainage=..., screen_length=...)`` gives ``(flume result,
    runout)`` (``verification.seed_chapter4_run``, short). Returns ``(max |state(C = 1e16) - state(ideal)|, max |state(C =
    1e-16) - state(no screen)|, steps, nodes)`` over the final nodes' positions (m), heights (m) and speeds
    (m/s), each relative to that field's largest magnitude in the reference run."""
    from .config import ScreenDrainage
    from .sph import H, VX, X

    def state(res):
        return res.final[:, [X, H, VX]]

    ideal = run(screen_drainage=None, screen_length=5.0)[0]
    wide = run(screen_drainage=ScreenDrainage(conductivity=RUN_CONDUCTANCE[0], thickness=1.0), screen_length=5.0)[0]
    none = run(screen_drainage=None, screen_length=0.0)[0]
    tight = run(screen_drainage=ScreenDrainage(conductivity=RUN_CONDUCTANCE[1], thickness=1.0), screen_length=5.0)[0]

    def diff(a, b):
        sa, sb = state(a), state(b)
        if sa.shape != sb.shape:
            return math.inf
        return float(np.max(np.abs(sa - sb) / np.max(np.abs(sb), axis=0)))

    steps = ideal.steps + wide.steps + none.steps + tight.steps
    return diff(wide, ideal), diff(tight, none), steps, ideal.node_count


CLOG = dict(height=1.0, cv=10.0, k=1e-4, conductance=1e-5, open_fraction=0.8, depth=0.01, end_time=5000.0)
"""The clogging check (:func:`clogging_errors`): a static column 1 m high, of consolidation time ``H²/cv`` = 0.1 s
and ``Bi0 = C0 H / k = 0.1``, over a screen of clean conductance ``C0`` (1/s) and open fraction ``f0`` that clogs
over ``L_c = depth`` (m) of drained water; ``L_c / q0`` ≈ 1100 s, the run 5000 s."""


def clogging_reference(t: float, *, height: float, k: float, conductance: float, depth: float, **_) -> float:
    """The depth of water drained per unit screen area by ``t`` (m) through a screen that clogs as
    ``C = C0 exp(-D / L_c)`` (docs/model.md §6.1) under a static saturated column whose profile keeps up with the
    screen (its consolidation time ``H²/cv`` short against the clogging's): the column and the screen in series
    pass ``dD/dt = H / (1/C + H/k)``, so ``t(D) = L_c (e^{D/L_c} - 1) / (C0 H) + D / k``, inverted by Newton."""
    d = 0.0
    for _ in range(100):
        e = math.exp(d / depth)
        resid = depth * (e - 1.0) / (conductance * height) + d / k - t
        step = resid / (e / (conductance * height) + 1.0 / k)
        d -= step
        if abs(step) <= 1e-15 * max(d, 1e-300):
            break
    return d


def clogging_run(dt: float, *, height: float, cv: float, k: float, conductance: float, open_fraction: float,
                 depth: float, end_time: float):
    """The clogging column through the run's kernels: ``porepressure.step_columns`` over the screen, the volume
    booked per unit plan area as ``columns.pore_pressure_step`` books it, ``columns.clog_screens`` after each step;
    from the screen's steady profile at ``C0``. Returns ``(drained depth D (m), open fraction f at the end)``."""
    from .columns import clog_screens

    points = 11
    dp = np.zeros((1, points))
    h = np.full(1, height)
    bi0 = conductance * height / k
    base = -RHO_W * G * height
    dp[0] = bi0 / (1.0 + bi0) * base * (1.0 - pp.zeta_nodes(points))
    cond = np.array([0.0, conductance])
    clogging = np.array([[0.0, conductance], [math.inf, depth * 1.0]])  # a plan area of 1 m²
    volume = np.zeros(2)
    node_cond = np.zeros(1)
    load = pp.ColumnLoad(h, np.zeros(1), np.full(1, cv), np.full(1, RHO_SUB), h.copy(), np.full(1, k),
                         np.zeros(1), np.full(1, True), node_cond)
    out = (np.zeros(1), np.zeros(1), np.zeros(1))
    work = pp.column_work(1, points)
    basis, eig = pp.column_operators(points)
    t = 0.0
    while t < end_time * (1 - 1e-12):
        step = min(dt, end_time - t)
        node_cond[0] = cond[1]
        pp.step_columns(dp, 1, step, G, RHO_W, load, out, work, (basis, eig, pp.EXPONENTIAL))
        volume[1] += out[2][0] * step * 1.0
        clog_screens(volume, clogging, cond)
        t += step
    return float(volume[1]), open_fraction * float(cond[1]) / conductance


def clogging_errors(dt: float) -> tuple[float, float]:
    """The clogging column at step ``dt`` (s) against :func:`clogging_reference`: ``(|D - D_ref| / D_ref,
    |f - f_ref| / f_ref)`` at the end. The law is explicit in time (each step's conductance from its start's
    volume), so both fall as ``dt``."""
    d, f = clogging_run(dt, **CLOG)
    d_ref = clogging_reference(CLOG["end_time"], **CLOG)
    f_ref = CLOG["open_fraction"] * math.exp(-d_ref / CLOG["depth"])
    return abs(d - d_ref) / d_ref, abs(f - f_ref) / f_ref


__all__ = ["column_run", "clogging_reference", "clogging_run", "clogging_errors", "series_errors", "limit_errors", "run_limit_errors", "BIOT", "TIMES"]
