"""A column over a semi-permeable screen: the Robin base of the pore-pressure columns (docs/model.md §6).

A screen of open-area fraction ``f`` whose mesh and filter cake pass water with a conductivity ``k_s`` (m/s) over a
thickness ``d_s`` (m) lets out, per unit plan area, the Darcy flux

    q = f (k_s / d_s) pw,b / (ρw g) = C pw,b / (ρw g),        C = f k_s / d_s  (1/s, the screen's conductance)

where ``pw,b = ρw g h_sat + Δpb`` is the pore pressure at the base above the atmospheric outlet below the screen
(the screen's own elevation head ``d_s`` is neglected against the column's). The column above passes the same
flux, ``q = (k / (ρw g)) ∂Δp/∂x3 |b``, so in ``ζ = x3/h`` the base condition reads

    ∂Δp/∂ζ |0 = Bi (Δp0 - b),        Bi = C h / k = f k_s h / (k d_s),        b = -ρw g h_sat,

Terzaghi's column with a semi-permeable boundary: ``Bi → ∞`` is the drained screen (``Δp0 = b``), ``Bi = 0`` the
impermeable bed. Discretised with the ghost node ``Δp[-1] = Δp[1] - 2 Δζ Bi (Δp0 - b)`` (second order, like the
impermeable base's), the linear profile ``A (1 - ζ)`` with ``A = Bi b / (1 + Bi)`` is the exact discrete steady
state, and the remainder decays in the eigenvectors of the Robin ζ-Laplacian on nodes 0..N-1 (``N = nz - 1``, the
top fixed at 0). With ``c = 1 - x`` these are ``v_j = U_{N-1-j}(c)`` (Chebyshev polynomials of the second kind, the
interior rows' recurrence run down from the top), with eigenvalue ``ℓ = -2 x / Δζ²``; the base row selects the
``N`` values of ``x`` where

    P(x) = U_{N-2}(c) - (c + Δζ Bi) U_{N-1}(c) = 0,

the characteristic polynomial of the column. Its roots interlace with those of ``U_{N-1}`` (the drained base's
``x = 1 - cos(mπ/N)``), one in each gap and the last below ``c = cos((N-1)π/N)`` down to Gershgorin's bound
``c ≥ -1 - Δζ Bi``. With ``c = cos θ`` (``U_m = sin((m+1)θ) / sin θ``) the first ``N - 1`` solve
``tan(Nθ) = -sin θ / (Δζ Bi)``, one in each ``θ ∈ (kπ/N, (k+1)π/N)`` and monotone there: a few Newton steps of
O(1) each; the last, which passes ``c = -1`` once ``Δζ Bi > 1/N``, by Newton's method on ``P`` itself kept inside
its bracket. Both to round-off (within 7e-16 of the exact roots, computed in rational arithmetic, at 2 to 40
segments and ``Δζ Bi`` from 1e-14 to 1e13). The modes are orthogonal in the weighted product
``Σ wj uj vj`` (``w0 = 1/2``, else 1), as the impermeable base's cosines are, so each mode advances exactly over the
step as in ``porepressure`` (``exp(z)`` and ``φ1``, ``φ2`` for the step-averaged basal flux). The eigenvectors
depend on ``Bi = C h / k``, which changes with the height, so they are found per column and step: ``N`` roots of a
few Newton steps each (the last ``N`` operations a step), ``N`` recurrences of ``N`` for the modes, ``N²`` for the
transforms. Measured per column and step on one thread (a call from Python, ~1 µs of it the call): 5.5 µs against
a drained column's 1.5 µs at 11 points, 9.4 against 3.2 µs at 21, 33 against 5.3 µs at 41 (the roots bisected
took 35, 169 and 649 µs).
"""

from __future__ import annotations

import math

from ._jit import kernel

_RESCALE = 1e150  # the recurrences grow like (2|c|)^m below c = -1: rescaled before they overflow
_MAX_ITERATIONS = 400  # Newton or bisection steps: the bracket halves at least every other one
_NEWTON_TOL = 1e-10  # a relative Newton step this small leaves an error of its square: round-off


@kernel
def phi1(z):
    """``(e^z - 1) / z``, with its limit 1 at z = 0 (expm1 keeps it accurate for small |z|)."""
    if z == 0.0:
        return 1.0
    return math.expm1(z) / z


@kernel
def phi2(z):
    """``(e^z - 1 - z) / z²``; a short series near 0, where the difference cancels."""
    if abs(z) < 1e-3:
        return 0.5 + z / 6.0 + z * z / 24.0
    return (math.expm1(z) - z) / (z * z)


@kernel
def _characteristic(x, n_seg, bi_dz):
    """``P(x) = U_{N-2}(c) - (c + Δζ Bi) U_{N-1}(c)``, ``c = 1 - x``, and ``P'(x)``. The recurrence
    ``U_{m+1} = 2c U_m - U_{m-1}`` runs on the differences ``D_m = U_m - U_{m-1}`` (``D_{m+1} = D_m - 2x U_m``),
    which keeps ``x`` to full relative precision near ``c = 1``, and its derivative alongside; both are rescaled
    together before they overflow (below ``c = -1`` they grow like ``(2|c|)^m``), so their signs and their ratio,
    the Newton step, are what they give."""
    u_prev = 1.0  # U_0
    du_prev = 0.0
    d = 1.0 - 2.0 * x  # D_1 = U_1 - U_0
    dd = -2.0
    u = u_prev + d  # U_1
    du = du_prev + dd
    for _ in range(2, n_seg):
        dd = dd - 2.0 * u - 2.0 * x * du
        d = d - 2.0 * x * u
        u_prev, du_prev = u, du
        u = u + d
        du = du + dd
        if abs(u) > _RESCALE or abs(du) > _RESCALE:
            u /= _RESCALE
            u_prev /= _RESCALE
            d /= _RESCALE
            du /= _RESCALE
            du_prev /= _RESCALE
            dd /= _RESCALE
    c = (1.0 - x) + bi_dz
    return u_prev - c * u, du_prev + u - c * du


@kernel
def _angle_root(k, n_seg, bi_dz):
    """Root ``k < N - 1`` as an angle: with ``c = cos θ``, ``U_m = sin((m+1)θ) / sin θ``, and ``P = 0`` reads
    ``tan(Nθ) = -sin θ / (Δζ Bi)``, one root in each bracket ``θ ∈ (kπ/N, (k+1)π/N)``:

        g(θ) = Nθ - (k+1)π + atan(sin θ / (Δζ Bi)) = 0,      g'(θ) = N + Δζ Bi cos θ / ((Δζ Bi)² + sin² θ) > 0

    (``|Δζ Bi cos θ / ((Δζ Bi)² + sin² θ)| ≤ 1 / (2 sin θ) < N`` there), solved by Newton's method from the
    bracket's midpoint and kept in the bracket. Returns ``x = 1 - cos θ = 2 sin²(θ/2)`` (full relative precision
    for the slow modes, whose ``θ`` is small)."""
    lo = k * math.pi / n_seg
    hi = (k + 1) * math.pi / n_seg
    top = (k + 1) * math.pi
    theta = (top - math.atan(math.sin(0.5 * (lo + hi)) / bi_dz)) / n_seg  # one fixed-point step from the middle
    for _ in range(_MAX_ITERATIONS):
        s = math.sin(theta)
        g = n_seg * theta - top + math.atan(s / bi_dz)
        dg = n_seg + bi_dz * math.cos(theta) / (bi_dz * bi_dz + s * s)
        step = g / dg
        nxt = theta - step
        if g > 0.0:
            hi = min(hi, theta)
        else:
            lo = max(lo, theta)
        if abs(step) <= _NEWTON_TOL * theta:
            theta = nxt
            break
        theta = nxt if lo < nxt < hi else 0.5 * (lo + hi)
    half = math.sin(0.5 * theta)
    return 2.0 * half * half


@kernel
def robin_root(k, n_seg, bi_dz):
    """The ``k``-th root ``x_k`` (k = 0..N-1, slowest first) of the characteristic polynomial of a column of ``N``
    segments over a semi-permeable base with ``Δζ Bi = bi_dz`` > 0; ``ℓ_k = -2 x_k / Δζ²``. Each lies between the
    drained base's roots ``1 - cos(mπ/N)``: all but the last from their angle (:func:`_angle_root`, a few Newton
    steps of O(1) each); the last, in ``(1 - cos((N-1)π/N), 2 + Δζ Bi)`` and beyond ``c = -1`` once
    ``Δζ Bi > 1/N``, by Newton's method on ``P`` kept inside its bracket (a step that would leave it bisects
    instead; each evaluation's sign narrows it), to round-off. As ``Bi`` grows each root but the last tends to
    the upper end of its bracket (the drained base's), the last to ``1 + Δζ Bi`` (the base node's own decay)."""
    if k < n_seg - 1:
        return _angle_root(k, n_seg, bi_dz)
    lo = 1.0 - math.cos(k * math.pi / n_seg)
    hi = 2.0 + bi_dz
    # The sign at the lower end from theory, U_{N-2} = (-1)^(k+1) where U_{N-1} vanishes: evaluated there, the
    # round-off of U_{N-1} times a large Δζ Bi can flip it, and the root of the bracket below lies just there.
    s_lo = -1.0 if k % 2 == 0 else 1.0
    # from the large-Bi limit 1 + Δζ Bi when that lies in the bracket, else its middle
    x = 1.0 + bi_dz if lo < 1.0 + bi_dz < hi else 0.5 * (lo + hi)
    for _ in range(_MAX_ITERATIONS):
        p, dp = _characteristic(x, n_seg, bi_dz)
        if p == 0.0:
            return x
        if math.copysign(1.0, p) == s_lo:
            lo = x
        else:
            hi = x
        step = p / dp if dp != 0.0 else math.inf
        nxt = x - step
        if abs(step) <= _NEWTON_TOL * x:
            # converged (quadratically: the step after this one would be round-off); a last step that the
            # round-off of P pushes past the bracket's end is not taken
            return nxt if lo <= nxt <= hi else x
        if not (lo < nxt < hi):
            nxt = 0.5 * (lo + hi)  # Newton left the bracket: bisect
            if nxt <= lo or nxt >= hi:
                return x
        x = nxt
    return x


@kernel
def robin_mode(x, v):
    """The eigenvector ``v_j = U_{N-1-j}(1 - x)`` of root ``x`` on nodes 0..N-1 into ``v`` (length ≥ N + 1; node
    N, the drained top, gets 0), scaled to a largest entry of 1; returns ``Σ wj vj²``."""
    n_seg = v.shape[0] - 1
    v[n_seg] = 0.0
    v[n_seg - 1] = 1.0
    d = 1.0  # D_0 = U_0 - U_{-1}
    for j in range(n_seg - 2, -1, -1):
        d = d - 2.0 * x * v[j + 1]
        v[j] = v[j + 1] + d
        if abs(v[j]) > _RESCALE:
            for jj in range(j, n_seg):
                v[jj] /= _RESCALE
            d /= _RESCALE
    # to a largest entry of 1, so that the squares below cannot overflow
    big = 0.0
    for j in range(n_seg):
        big = max(big, abs(v[j]))
    for j in range(n_seg):
        v[j] /= big
    norm = 0.5 * v[0] * v[0]
    for j in range(1, n_seg):
        norm += v[j] * v[j]
    return norm


@kernel
def advance_robin(u, diff, dt, src_load, src_const, bi, base_value, acc, v):
    """Advance one column exactly over ``dt`` (frozen coefficients) over a semi-permeable base
    ``∂Δp/∂ζ = Bi (Δp0 - b)``, ``b = base_value`` (Pa), ``bi`` = Bi > 0 (see the module docstring).

    ``u`` (Pa, length nz) is updated in place; ``diff = cv/h²`` (1/s); the source is ``src_load (1 - ζ) +
    src_const`` (Pa/s); ``acc``, ``v`` scratch rows of length nz. Returns the step-averaged ``∂Δp/∂ζ`` at the base
    (Pa), :func:`basal_gradient` of the step-averaged values."""
    nz = u.shape[0]
    n_seg = nz - 1
    dz = 1.0 / n_seg
    bi_dz = bi * dz
    steady = bi / (1.0 + bi) * base_value  # A of the steady profile A (1 - ζ)
    for j in range(nz):
        acc[j] = steady * (1.0 - j * dz)
    # step averages at nodes 0, 1, 2 (node 2 is the top when nz = 3), the base's as its excess over b
    excess0 = -base_value / (1.0 + bi)
    ubar1 = steady * (1.0 - dz)
    ubar2 = steady * (1.0 - 2.0 * dz) if nz > 3 else 0.0
    for k in range(n_seg):
        x = robin_root(k, n_seg, bi_dz)
        norm = robin_mode(x, v)
        ak = 0.5 * v[0] * (u[0] - steady)
        sk = 0.5 * v[0] * (src_load + src_const)
        for j in range(1, n_seg):
            w = v[j]
            ak += w * (u[j] - steady * (1.0 - j * dz))
            sk += w * (src_load * (1.0 - j * dz) + src_const)
        ak /= norm
        sk /= norm
        z = diff * (-2.0 * x / (dz * dz)) * dt
        a_new = math.exp(z) * ak + dt * phi1(z) * sk
        abar = phi1(z) * ak + dt * phi2(z) * sk
        excess0 += v[0] * abar
        ubar1 += v[1] * abar
        if nz > 3:
            ubar2 += v[2] * abar
        for j in range(n_seg):
            acc[j] += v[j] * a_new
    for j in range(n_seg):
        u[j] = acc[j]
    u[n_seg] = 0.0
    return basal_gradient(bi, dz, excess0, base_value + excess0, ubar1, ubar2)


@kernel
def basal_gradient(bi, dz, excess0, u0, u1, u2):
    """``∂Δp/∂ζ`` at a semi-permeable base (Pa) from the base's excess over the outlet ``Δp0 - b`` and the values
    at nodes 0, 1, 2: the blend ``w Bi (Δp0 - b) + (1 - w) (-3 Δp0 + 4 Δp1 - Δp2) / (2 Δζ)``,
    ``w = 1 / (1 + Δζ Bi)``. Both are second-order values of the same gradient: the first is the base condition
    itself (the flux the ghost node passes), the second the drained base's one-sided difference. The weight, the
    column cell's conductance against the screen's, makes ``Bi → 0`` the impermeable base's zero flux and
    ``Bi → ∞`` the drained base's flux, each to ``O(1/(Δζ Bi))`` or ``O(Bi)``; and ``w Bi ≤ 1/Δζ`` keeps the
    round-off of ``Δp0 - b`` from being multiplied by a large ``Bi``."""
    w = 1.0 / (1.0 + bi * dz)
    return w * bi * excess0 + (1.0 - w) * (-3.0 * u0 + 4.0 * u1 - u2) / (2.0 * dz)


__all__ = ["phi1", "phi2", "robin_root", "robin_mode", "advance_robin", "basal_gradient"]
