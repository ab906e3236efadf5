"""Exact and analytical reference solutions used to verify the SPH solver.

Every function is a pure function of position/time and keyword-only physical
parameters.  All quantities are SI (metres, seconds, kilograms, pascals);
angles are given in degrees where the parameter name ends in ``_deg``.  The
gravitational acceleration ``g`` defaults to 9.81 m/s^2.

Contents
--------
* Ritter dry-bed dam break:      :func:`ritter_height`, :func:`ritter_velocity`,
  :func:`ritter_threshold_front`
* Savage-Hutter parabolic cap:   :func:`savage_hutter_shape`,
  :func:`savage_hutter_centre`, :func:`savage_hutter_height`
* Bingham (yield-stress) deposit: :func:`bingham_deposit_height`,
  :func:`bingham_deposit_front`, :func:`bingham_critical_thickness`
* Terzaghi consolidation:        :func:`terzaghi_basal_ratio`,
  :func:`terzaghi_profile`, :func:`semipermeable_consolidation` (a
  semi-permeable base, the column over a screen)

Only numpy is used.
"""

import math

import numpy as np

__all__ = [
    "ritter_height",
    "ritter_velocity",
    "ritter_threshold_front",
    "savage_hutter_shape",
    "savage_hutter_centre",
    "savage_hutter_height",
    "bingham_deposit_height",
    "bingham_deposit_front",
    "bingham_critical_thickness",
    "terzaghi_basal_ratio",
    "terzaghi_profile",
    "semipermeable_consolidation",
    "semipermeable_drained_volume",
    "resistance_decay_speed",
]


def _scalar_or_array(a):
    """Return a Python float for 0-d results, the array otherwise."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        return float(a)
    return a


def _check_time(t):
    if t < 0.0:
        raise ValueError(f"time must be non-negative, got t={t!r}")


# ---------------------------------------------------------------------------
# 1. Ritter dry-bed dam break
# ---------------------------------------------------------------------------

def ritter_height(x, t, *, h0, g=9.81):
    """Water depth of the Ritter (1892) dry-bed dam-break solution.

    Frictionless horizontal bed, dam at ``x = 0`` removed instantaneously at
    ``t = 0``; reservoir of depth ``h0`` occupies ``x < 0`` (infinitely long),
    the bed ``x > 0`` is dry.  With ``c0 = sqrt(g h0)``::

        h(x, t) = h0                           for x <= -c0 t
        h(x, t) = (2 c0 - x/t)^2 / (9 g)       for -c0 t < x < 2 c0 t
        h(x, t) = 0                            for x >= 2 c0 t

    At ``t = 0`` the initial step is returned: ``h0`` for ``x <= 0`` and 0 for
    ``x > 0``.

    Parameters
    ----------
    x : float or array_like
        Position along the channel [m]; the dam is at ``x = 0``.
    t : float
        Time since the dam break [s], ``t >= 0``.
    h0 : float
        Initial reservoir depth [m].
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        Depth ``h`` [m], same shape as ``x``.
    """
    t = float(t)
    _check_time(t)
    x = np.asarray(x, dtype=float)
    if t == 0.0:
        return _scalar_or_array(np.where(x <= 0.0, float(h0), 0.0))
    c0 = math.sqrt(g * h0)
    fan = (2.0 * c0 - x / t) ** 2 / (9.0 * g)
    h = np.where(x <= -c0 * t, float(h0),
                 np.where(x < 2.0 * c0 * t, fan, 0.0))
    return _scalar_or_array(h)


def ritter_velocity(x, t, *, h0, g=9.81):
    """Depth-averaged velocity of the Ritter dry-bed dam-break solution.

    Same set-up as :func:`ritter_height`; with ``c0 = sqrt(g h0)``::

        u(x, t) = 2/3 (x/t + c0)    for -c0 t < x < 2 c0 t   (rarefaction fan)
        u(x, t) = 0                 elsewhere (still reservoir / dry bed)

    At ``t = 0`` the fluid is at rest everywhere (``u = 0``).

    Parameters
    ----------
    x : float or array_like
        Position [m], dam at ``x = 0``.
    t : float
        Time [s], ``t >= 0``.
    h0 : float
        Initial reservoir depth [m].
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        Velocity ``u`` [m/s], same shape as ``x``.
    """
    t = float(t)
    _check_time(t)
    x = np.asarray(x, dtype=float)
    if t == 0.0:
        return _scalar_or_array(np.zeros_like(x))
    c0 = math.sqrt(g * h0)
    in_fan = (x > -c0 * t) & (x < 2.0 * c0 * t)
    u = np.where(in_fan, (2.0 / 3.0) * (x / t + c0), 0.0)
    return _scalar_or_array(u)


def ritter_threshold_front(t, *, h0, fraction=0.01, g=9.81):
    """Position of a depth-threshold "front" in the Ritter solution.

    The exact Ritter front ``x = 2 c0 t`` has zero depth and is not visible in
    a particle or grid solution, so fronts are usually measured as the
    farthest point where ``h >= fraction * h0``.  Solving
    ``(2 c0 - x/t)^2 / (9 g) = fraction * h0`` for ``x`` gives::

        x_front(t) = (2 c0 - sqrt(9 g fraction h0)) t,    c0 = sqrt(g h0)

    (for ``fraction = 0.01``: ``(2 c0 - sqrt(0.09 g h0)) t = 1.7 c0 t``).

    Parameters
    ----------
    t : float or array_like
        Time [s], ``t >= 0``.
    h0 : float
        Initial reservoir depth [m].
    fraction : float
        Depth threshold as a fraction of ``h0``, ``0 < fraction <= 1`` [-].
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        Front position [m], same shape as ``t``.
    """
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction!r}")
    t = np.asarray(t, dtype=float)
    if np.any(t < 0.0):
        raise ValueError("time must be non-negative")
    c0 = math.sqrt(g * h0)
    speed = 2.0 * c0 - math.sqrt(9.0 * g * fraction * h0)
    return _scalar_or_array(speed * t)


# ---------------------------------------------------------------------------
# 2. Savage-Hutter similarity solution (parabolic cap)
# ---------------------------------------------------------------------------

_SH_SERIES_END = 0.1      # nondimensional time where the series hands over
_SH_STEP = 1.0e-4         # RK4 step in nondimensional time


def _sh_constants(zeta_deg, delta_deg, Lx, Ly, H):
    zeta = math.radians(zeta_deg)
    delta = math.radians(delta_deg)
    A = math.sin(zeta)
    C = math.cos(zeta) * math.tan(delta)
    if not (0.0 < zeta < 0.5 * math.pi):
        raise ValueError("zeta_deg must lie strictly between 0 and 90 degrees")
    if A - C <= 0.0:
        raise ValueError(
            "Savage-Hutter similarity solution needs zeta_deg > delta_deg "
            "(otherwise the cap does not accelerate)")
    B = (H / Lx) * math.cos(zeta)
    D = (H / Ly) ** 2 * (Lx / H) * math.cos(zeta)
    E = (A - C) / A
    return A, B, C, D, E


def _sh_rhs(tau, state, B, D, K):
    """Right-hand side of the first-order system; K = C/(A-C)."""
    gs, dg, fs, df = state
    ddg = 2.0 * B / (gs * gs * fs)
    ddf = 2.0 * D / (gs * fs * fs) - K * df / tau
    return (dg, ddg, df, ddf)


def _sh_rk4_step(tau, state, h, B, D, K):
    k1 = _sh_rhs(tau, state, B, D, K)
    s2 = tuple(s + 0.5 * h * k for s, k in zip(state, k1, strict=True))
    k2 = _sh_rhs(tau + 0.5 * h, s2, B, D, K)
    s3 = tuple(s + 0.5 * h * k for s, k in zip(state, k2, strict=True))
    k3 = _sh_rhs(tau + 0.5 * h, s3, B, D, K)
    s4 = tuple(s + h * k for s, k in zip(state, k3, strict=True))
    k4 = _sh_rhs(tau + h, s4, B, D, K)
    return tuple(
        s + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
        for s, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True))


def _sh_shape_nondim(taus, B, C, D, E, A):
    """g, f at the sorted nondimensional times ``taus`` (1-d array)."""
    K = C / (A - C)
    out_g = np.empty_like(taus)
    out_f = np.empty_like(taus)

    def series(tau):
        return (1.0 + B * tau * tau, 2.0 * B * tau,
                1.0 + D * E * tau * tau, 2.0 * D * E * tau)

    tau = _SH_SERIES_END
    state = series(tau)
    for i, target in enumerate(taus):
        if target <= _SH_SERIES_END:
            gs, _, fs, _ = series(target)
            out_g[i], out_f[i] = gs, fs
            continue
        # March with fixed steps; the last step is shortened to land exactly.
        n = int(math.ceil((target - tau) / _SH_STEP - 1e-9))
        if n > 0:
            h = (target - tau) / n
            for _ in range(n):
                state = _sh_rk4_step(tau, state, h, B, D, K)
                tau += h
        tau = target
        out_g[i], out_f[i] = state[0], state[2]
    return out_g, out_f


def savage_hutter_shape(t, *, zeta_deg, delta_deg, Lx, Ly, H, g=9.81):
    """Stretching factors g(t), f(t) of the Savage-Hutter parabolic cap.

    Similarity solution of Hutter, Siegel, Savage & Nohguchi (1993) for a
    granular cap released from rest on a plane of inclination ``zeta`` with
    basal friction angle ``delta`` and earth-pressure coefficient ``K = 1``.
    The cap keeps the shape
    ``h = H/(f g) [1 - ((x-xc)/(Lx g))^2 - (y/(Ly f))^2]_+``, where ``g`` and
    ``f`` are the downslope and cross-slope stretching factors.

    With ``A = sin zeta``, ``C = cos zeta tan delta``,
    ``B = (H/Lx) cos zeta``, ``D = (H/Ly)^2 (Lx/H) cos zeta`` and the
    nondimensional time ``t* = t / sqrt(Lx/g)``::

        d2g/dt*2 = 2 B / (g^2 f)
        d2f/dt*2 = 2 D / (g f^2) - C/(A-C) (df/dt*) / t*
        g(0) = f(0) = 1,   g'(0) = f'(0) = 0

    The singular term is handled with the series ``g = 1 + B t*^2``,
    ``f = 1 + D E t*^2`` (``E = (A-C)/A``) up to ``t* = 0.1``; beyond that a
    fixed-step RK4 (step 1e-4 in ``t*``) is used.

    Parameters
    ----------
    t : float or array_like
        Time since release [s], ``t >= 0``.
    zeta_deg : float
        Slope inclination [deg].
    delta_deg : float
        Basal friction angle [deg], must be smaller than ``zeta_deg``.
    Lx, Ly : float
        Initial downslope / cross-slope half-lengths of the cap [m].
    H : float
        Initial (bed-normal) cap height at the centre [m].
    g : float
        Gravitational acceleration [m/s^2] (used in ``t*``).

    Returns
    -------
    (gx, fy) : tuple of float or ndarray
        Dimensionless stretching factors, each shaped like ``t``.
    """
    A, B, C, D, E = _sh_constants(zeta_deg, delta_deg, Lx, Ly, H)
    t_arr = np.asarray(t, dtype=float)
    if np.any(t_arr < 0.0):
        raise ValueError("time must be non-negative")
    taus = (t_arr / math.sqrt(Lx / g)).ravel()
    order = np.argsort(taus, kind="stable")
    gs_sorted, fs_sorted = _sh_shape_nondim(taus[order], B, C, D, E, A)
    gs = np.empty_like(taus)
    fs = np.empty_like(taus)
    gs[order] = gs_sorted
    fs[order] = fs_sorted
    return (_scalar_or_array(gs.reshape(t_arr.shape)),
            _scalar_or_array(fs.reshape(t_arr.shape)))


def savage_hutter_centre(t, *, zeta_deg, delta_deg, Lx=None, Ly=None, H=None,
                         g=9.81):
    """Downslope displacement of the Savage-Hutter cap centre.

    The centre of mass moves with constant acceleration ``(A - C) g``::

        xc(t) = (A - C) g t^2 / 2,   A = sin zeta,  C = cos zeta tan delta

    measured along the slope from the cap's initial centre.  ``Lx``, ``Ly``
    and ``H`` do not enter; they are accepted (and ignored) so the same
    parameter set can be passed to all ``savage_hutter_*`` functions.

    Parameters
    ----------
    t : float or array_like
        Time since release [s].
    zeta_deg, delta_deg : float
        Slope inclination and basal friction angle [deg].
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        Slope-aligned displacement ``xc`` [m].
    """
    zeta = math.radians(zeta_deg)
    A = math.sin(zeta)
    C = math.cos(zeta) * math.tan(math.radians(delta_deg))
    if A - C <= 0.0:
        raise ValueError("Savage-Hutter solution needs zeta_deg > delta_deg")
    t = np.asarray(t, dtype=float)
    return _scalar_or_array(0.5 * (A - C) * g * t * t)


def savage_hutter_height(x, y, t, *, zeta_deg, delta_deg, Lx, Ly, H, g=9.81):
    """Bed-normal thickness of the Savage-Hutter parabolic cap.

    ::

        h(x, y, t) = H / (f g) * [1 - ((x - xc)/(Lx g))^2 - (y/(Ly f))^2]_+

    with ``g(t), f(t)`` from :func:`savage_hutter_shape` and ``xc(t)`` from
    :func:`savage_hutter_centre`.  The volume ``pi/2 H Lx Ly`` is conserved.

    Parameters
    ----------
    x, y : float or array_like
        Slope-aligned coordinates [m]: ``x`` downslope measured from the cap's
        initial centre, ``y`` across the slope.  Broadcast together.
    t : float
        Time since release [s] (scalar).
    zeta_deg, delta_deg : float
        Slope inclination and basal friction angle [deg].
    Lx, Ly, H : float
        Initial half-lengths and centre height of the cap [m].
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        Thickness ``h`` [m], normal to the bed.
    """
    params = dict(zeta_deg=zeta_deg, delta_deg=delta_deg, Lx=Lx, Ly=Ly, H=H,
                  g=g)
    gs, fs = savage_hutter_shape(float(t), **params)
    xc = savage_hutter_centre(float(t), **params)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    bracket = 1.0 - ((x - xc) / (Lx * gs)) ** 2 - (y / (Ly * fs)) ** 2
    return _scalar_or_array(H / (fs * gs) * np.maximum(bracket, 0.0))


# ---------------------------------------------------------------------------
# 3. Bingham (yield-stress) deposit
# ---------------------------------------------------------------------------

def bingham_deposit_height(x, *, front, yield_stress, density, g=9.81):
    """Static profile of a yield-stress deposit on a horizontal bed.

    Balance of the hydrostatic pressure gradient and the basal yield stress,
    ``rho g h dh/dx = -tau_y``, integrated from the front ``x_f``::

        h(x)^2 = 2 (tau_y / (rho g)) (x_f - x)    for x < x_f
        h(x)   = 0                                 for x >= x_f

    For a deposit symmetric about ``x = 0`` pass ``abs(x)``.

    Parameters
    ----------
    x : float or array_like
        Position [m].
    front : float
        Front position ``x_f`` [m].
    yield_stress : float
        Yield stress ``tau_y`` [Pa].
    density : float
        Bulk density ``rho`` [kg/m^3].
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        Deposit thickness ``h`` [m].
    """
    x = np.asarray(x, dtype=float)
    k = yield_stress / (density * g)
    h = np.sqrt(2.0 * k * np.maximum(front - x, 0.0))
    return _scalar_or_array(h)


def bingham_deposit_front(volume_per_width, *, yield_stress, density, g=9.81,
                          symmetric=True):
    """Front position of a yield-stress deposit holding a given volume.

    Integrating the profile of :func:`bingham_deposit_height`
    (``k = tau_y/(rho g)``)::

        one-sided, 0 <= x <= x_f:   V = (2/3) sqrt(2 k) x_f^(3/2)
        symmetric, |x| <= x_f:      V = (4/3) sqrt(2 k) x_f^(3/2)

    hence ``x_f = (3 V / (2 sqrt(2 k)))^(2/3)`` (one-sided) or
    ``x_f = (3 V / (4 sqrt(2 k)))^(2/3)`` (symmetric).

    Parameters
    ----------
    volume_per_width : float or array_like
        Deposit volume per unit width ``V`` [m^2].
    yield_stress : float
        Yield stress ``tau_y`` [Pa].
    density : float
        Bulk density ``rho`` [kg/m^3].
    g : float
        Gravitational acceleration [m/s^2].
    symmetric : bool
        ``True``: deposit spans ``-x_f..x_f`` (profile in ``|x|``);
        ``False``: deposit spans ``0..x_f``.

    Returns
    -------
    float or ndarray
        Front position ``x_f`` [m] (half-length for the symmetric case).
    """
    v = np.asarray(volume_per_width, dtype=float)
    if np.any(v < 0.0):
        raise ValueError("volume_per_width must be non-negative")
    k = yield_stress / (density * g)
    factor = (4.0 if symmetric else 2.0) / 3.0 * math.sqrt(2.0 * k)
    return _scalar_or_array((v / factor) ** (2.0 / 3.0))


def bingham_critical_thickness(*, yield_stress, density, slope_deg, g=9.81):
    """Critical (stopping) thickness of a yield-stress layer on a slope.

    An infinite uniform layer stays at rest while the basal shear stress
    ``rho g h sin theta`` is below the yield stress::

        h_c = tau_y / (rho g sin theta)

    Parameters
    ----------
    yield_stress : float
        Yield stress ``tau_y`` [Pa].
    density : float
        Bulk density ``rho`` [kg/m^3].
    slope_deg : float or array_like
        Slope angle ``theta`` [deg]; 0 gives ``inf``.
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float or ndarray
        Critical thickness ``h_c`` [m].
    """
    s = np.sin(np.radians(np.asarray(slope_deg, dtype=float)))
    with np.errstate(divide="ignore"):
        hc = yield_stress / (density * g * s)
    return _scalar_or_array(hc)


def bingham_steady_speed(thickness, *, yield_stress, viscosity, density, slope_deg, g=9.81):
    """Depth-averaged speed of a uniform, steady Bingham layer on a slope (m/s).

    The basal stress of a steady uniform layer balances its weight, ``tau_b = rho g h sin theta``; the
    depth-averaged Bingham relation (docs/model.md §4, the cubic ``2 tau_b^3 - (3 tau_y + 6 mu v / h) tau_b^2 +
    tau_y^3 = 0``, solved for ``v``) then gives, with ``zeta = tau_y / tau_b``::

        v = tau_b h / (6 mu) (1 - zeta)^2 (2 + zeta)

    the mean of a Bingham film's sheared layer under its plug. Zero where ``zeta >= 1`` (the
    layer is thinner than :func:`bingham_critical_thickness`).

    Parameters
    ----------
    thickness : float or array_like
        Layer thickness ``h`` [m], measured normal to the bed.
    yield_stress, viscosity, density : float
        ``tau_y`` [Pa], ``mu`` [Pa s], ``rho`` [kg/m^3].
    slope_deg : float
        Slope angle ``theta`` [deg].

    Returns
    -------
    float or ndarray
        Mean speed ``v`` [m/s].
    """
    h = np.asarray(thickness, dtype=float)
    tau_b = density * g * h * math.sin(math.radians(slope_deg))
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(tau_b > 0.0, yield_stress / tau_b, np.inf)
        v = np.where(zeta < 1.0, tau_b * h / (6.0 * viscosity) * (1.0 - zeta) ** 2 * (2.0 + zeta), 0.0)
    return _scalar_or_array(v)


# ---------------------------------------------------------------------------
# 4. Terzaghi one-dimensional consolidation
# ---------------------------------------------------------------------------

def _terzaghi_modes(terms):
    terms = int(terms)
    if terms < 1:
        raise ValueError("terms must be >= 1")
    return 0.5 * math.pi * (2.0 * np.arange(terms) + 1.0)


def terzaghi_basal_ratio(Tv, *, terms=200):
    """Basal excess pore-pressure ratio for 1-D Terzaghi consolidation.

    Column of height ``H`` with drained top, impermeable base, and a linear
    initial excess pore pressure, maximal (``dp_b0``) at the base and zero at
    the top.  With ``M = pi (2m + 1) / 2`` and time factor
    ``Tv = c_v t / H^2``::

        dp_base(Tv) / dp_b0 = sum_{m>=0} (2 / M^2) exp(-M^2 Tv)

    ``Tv = 0`` returns exactly 1 (the series converges slowly there).  For
    very small positive ``Tv`` the truncation error is about
    ``4/(pi^2 terms)`` when ``Tv << 1/terms^2``.

    Parameters
    ----------
    Tv : float or array_like
        Dimensionless time factor ``c_v t / H^2`` [-], ``>= 0``.
    terms : int
        Number of series terms.

    Returns
    -------
    float or ndarray
        Ratio ``dp_base / dp_b0`` [-], shaped like ``Tv``.
    """
    Tv = np.asarray(Tv, dtype=float)
    if np.any(Tv < 0.0):
        raise ValueError("Tv must be non-negative")
    M = _terzaghi_modes(terms)
    series = np.sum(2.0 / M**2 * np.exp(-np.multiply.outer(Tv, M**2)),
                    axis=-1)
    return _scalar_or_array(np.where(Tv == 0.0, 1.0, series))


def terzaghi_profile(zeta, Tv, *, terms=200):
    """Normalised excess pore-pressure profile for 1-D Terzaghi consolidation.

    Solves ``d(dp)/dTv = d2(dp)/dzeta2`` on ``0 <= zeta <= 1``
    (``zeta = x3/H``; 0 at the impermeable base, 1 at the drained top) with
    ``dp = 0`` at ``zeta = 1``, ``d(dp)/dzeta = 0`` at ``zeta = 0`` and the
    initial profile ``dp/dp_b0 = 1 - zeta``.  The eigenfunctions are
    ``cos(M zeta)`` with ``M = pi (2m + 1) / 2``, and the Fourier coefficients
    are ``2 int_0^1 (1 - zeta) cos(M zeta) dzeta = 2 (1 - cos M) / M^2
    = 2 / M^2``, so::

        dp(zeta, Tv) / dp_b0 = sum_{m>=0} (2 / M^2) cos(M zeta) exp(-M^2 Tv)

    which reduces to :func:`terzaghi_basal_ratio` at ``zeta = 0``.  At
    ``Tv = 0`` the initial profile ``1 - zeta`` is returned exactly.

    Parameters
    ----------
    zeta : float or array_like
        Normalised height above the base ``x3/H`` [-], in ``[0, 1]``.
    Tv : float or array_like
        Time factor ``c_v t / H^2`` [-], ``>= 0``; broadcast against ``zeta``.
    terms : int
        Number of series terms.

    Returns
    -------
    float or ndarray
        ``dp / dp_b0`` [-], with the broadcast shape of ``zeta`` and ``Tv``.
    """
    zeta, Tv = np.broadcast_arrays(np.asarray(zeta, dtype=float),
                                   np.asarray(Tv, dtype=float))
    if np.any(Tv < 0.0):
        raise ValueError("Tv must be non-negative")
    if np.any((zeta < 0.0) | (zeta > 1.0)):
        raise ValueError("zeta must lie in [0, 1]")
    M = _terzaghi_modes(terms)
    modes = (2.0 / M**2) * np.cos(np.multiply.outer(zeta, M)) \
        * np.exp(-np.multiply.outer(Tv, M**2))
    series = np.sum(modes, axis=-1)
    return _scalar_or_array(np.where(Tv == 0.0, 1.0 - zeta, series))


def _semipermeable_modes(biot, initial, outlet, terms):
    """``(l_n, coefficients, A)`` of :func:`semipermeable_consolidation`'s series."""
    if not biot >= 0.0:
        raise ValueError("biot must be non-negative")
    n = np.arange(1, terms + 1, dtype=float)
    if biot == 0.0:
        lam, steady = (n - 0.5) * math.pi, 0.0
    elif math.isinf(biot):
        lam, steady = n * math.pi, float(outlet)
    else:
        lo, hi = (n - 0.5) * math.pi, n * math.pi
        s_lo = np.sign(biot * np.sin(lo))
        for _ in range(200):  # bisection, each root in its own bracket
            mid = 0.5 * (lo + hi)
            same = np.sign(mid * np.cos(mid) + biot * np.sin(mid)) == s_lo
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        lam, steady = 0.5 * (lo + hi), biot * outlet / (1.0 + biot)
    coef = (initial - steady) * (np.sin(lam) - lam * np.cos(lam)) / (lam**2 * (0.5 - np.sin(2.0 * lam) / (4.0 * lam)))
    return lam, coef, steady


def semipermeable_consolidation(zeta, Tv, *, biot, initial, outlet, terms=400):
    """Excess pore pressure (Pa) of a column drained at the top over a semi-permeable base (docs/model.md §6).

    Solves ``du/dTv = d2u/dzeta2`` (``zeta = x3/H``, ``Tv = cv t / H^2``) with
    ``u = 0`` at the top, ``du/dzeta = Bi (u - b)`` at the base (a screen of
    Biot number ``Bi = biot`` toward the outlet value ``b = outlet``) and the
    linear initial profile ``u = P0 (1 - zeta)``, ``P0 = initial``.  The
    steady state is ``A (1 - zeta)`` with ``A = Bi b / (1 + Bi)``; the rest
    decays in ``sin(l (1 - zeta))``, whose base condition
    ``l cos l + Bi sin l = 0`` (``tan l = -l / Bi``) puts one ``l_n`` in each
    ``((n - 1/2) pi, n pi)``.  With ``eta = 1 - zeta`` the coefficients are
    ``(P0 - A) int eta sin(l eta) / int sin^2(l eta)`` over ``[0, 1]``::

        u = A (1 - zeta) + sum_n c_n sin(l_n (1 - zeta)) exp(-l_n^2 Tv),
        c_n = (P0 - A) (sin l - l cos l) / (l^2 (1/2 - sin 2l / (4 l)))

    ``biot = 0`` is Terzaghi's impermeable base (:func:`terzaghi_profile`
    times ``P0``), ``biot = inf`` the drained one (``u(0) = b``).  ``Tv > 0``
    (the series converges slowly at 0, where the initial profile holds).
    """
    zeta = np.asarray(zeta, dtype=float)
    if not Tv > 0.0:
        raise ValueError("Tv must be positive")
    if np.any((zeta < 0.0) | (zeta > 1.0)):
        raise ValueError("zeta must lie in [0, 1]")
    lam, coef, steady = _semipermeable_modes(biot, initial, outlet, terms)
    modes = coef * np.sin(np.multiply.outer(1.0 - zeta, lam)) * np.exp(-lam**2 * Tv)
    return _scalar_or_array(steady * (1.0 - zeta) + np.sum(modes, axis=-1))


def semipermeable_drained_volume(Tv, *, biot, initial, outlet, height, cv, conductivity, unit_weight, terms=400):
    """The fluid volume per plan area (m) that leaves :func:`semipermeable_consolidation`'s column through its
    screen by ``Tv``: the screen's flux ``q = (C / (ρw g)) (u(0) - b)``, ``C = Bi k / H``, integrated in time with
    ``u(0) = A + sum c_n sin(l_n) exp(-l_n^2 Tv)``::

        V = (C / (ρw g)) [(A - b) t + (H^2 / cv) sum c_n sin(l_n) (1 - exp(-l_n^2 Tv)) / l_n^2],  t = Tv H^2 / cv

    ``height`` H (m), ``cv`` (m²/s), ``conductivity`` the column's k (m/s), ``unit_weight`` ρw g (N/m³); ``biot``
    finite and positive."""
    if not (0.0 < biot < math.inf) or not Tv > 0.0:
        raise ValueError("biot must be finite and positive, Tv positive")
    lam, coef, steady = _semipermeable_modes(biot, initial, outlet, terms)
    t = Tv * height * height / cv
    integral = (steady - outlet) * t + height * height / cv * float(
        np.sum(coef * np.sin(lam) * -np.expm1(-lam**2 * Tv) / lam**2))
    return biot * conductivity / height / unit_weight * integral

def resistance_decay_speed(t, *, v0, coefficient, height, effective_height=math.inf):
    """Speed (m/s) of a uniform layer sliding on a flat, frictionless bed through a uniform resistance area
    (docs/model.md §4.5): ``dv/dt = -k v²`` with ``k = (c_res / 2) min(h, h_eff) / h``, so

        v(t) = v0 / (1 + k v0 t)

    Parameters: ``t`` time (s, ≥ 0, scalar or array); ``v0`` initial speed (m/s); ``coefficient`` c_res (1/m);
    ``height`` the layer's bed-normal height h (m); ``effective_height`` h_eff (m, default the whole column).
    """
    t = np.asarray(t, dtype=float)
    if np.any(t < 0.0):
        raise ValueError("t must be non-negative")
    k = 0.5 * coefficient * min(height, effective_height) / height
    return _scalar_or_array(v0 / (1.0 + k * v0 * t))
