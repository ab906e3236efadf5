"""Excess pore pressure along depth: one finite-difference column per node (docs/model.md §1, §4, §5, §6).

Every node (every solid node in the two-phase model) carries a column ``Δp(ζ)``, ``ζ = x3/h ∈ [0, 1]``, on
``nz`` equally spaced points (index 0 the base ``ζ = 0``, index ``nz-1`` the top ``ζ = 1``), stored as one row of a
float64 array ``dp[n_nodes, nz]`` in Pa. The column moves and stretches with its node and obeys (thesis eq. 2.58)

    ∂Δp/∂t |ζ = ρ' g (dh/dt)(1 - ζ) + (cv / h²) ∂²Δp/∂ζ² - (Kv/α) (1/(1-n)) dn/dt

with ``ρ' = (1-n)(ρs - ρw)`` the submerged density (kg/m³), ``cv`` the consolidation coefficient (m²/s) and the
last (porosity) term present in the two-phase model only; the kernels take it precomputed per node (``dndt_term``).

Boundary conditions:

- top ``ζ = 1``: ``Δp = 0`` (drained free surface);
- base ``ζ = 0``: impermeable, ``∂Δp/∂ζ = 0``, discretised with a ghost node ``Δp[-1] = Δp[1]`` (second order);
- over an ideal drainage screen (docs/model.md §6) the base is drained: the total pore pressure there is
  atmospheric, ``pw,b = ρw g h_sat + Δpb = 0``, so ``Δpb = -ρw g h_sat`` (Dirichlet). Pore fluid then leaves through
  the base with the Darcy flux ``q = (k / (ρw g)) ∂Δp/∂x3 |b``, positive out of the column (see
  :func:`basal_darcy_flux`);
- over a screen of finite conductance ``C = f k_s / d_s`` the base is semi-permeable,
  ``∂Δp/∂ζ = Bi (Δpb + ρw g h_sat)`` with ``Bi = C h / k`` (Robin; :mod:`.robin`, which advances those columns).

Initial state (docs/model.md §5): linear, ``Δp = Ru ρ' g h (1 - ζ)``.

Closures (docs/model.md §4): Darcy drag ``Cd = n² ρw g / k`` or Anderson–Jackson drag
``Cd = n (1-n)(ρs - ρw) g / (VT n^m)``; consolidation coefficient ``cv = (Kv/α) n² / Cd`` with
``Kv = E / (3 (1 - 2ν))`` or the oedometer modulus, ``α = 1``; permeability ``k = n² ρw g / Cd``. With Darcy drag
``cv = k Kv / (ρw g)``, the classical value.

Time integration — the choice and why
-------------------------------------
The diffusion term is stiff: ``cv dt / (h/(nz-1))²`` is routinely 10³ or more, so it must be integrated without a
stability limit and without oscillation. Over one step the coefficients of a column (``h``, ``cv``, ``ρ'``,
``dh/dt``) are frozen, which leaves a linear constant-coefficient system ``du/dt = D L u + s`` (``D = cv/h²``,
``L`` the 3-point ζ-Laplacian with the ghost node or the Dirichlet base, ``s`` the source, constant over the step).
Its eigenvectors are known in closed form — ``cos(μk ζj)``, ``μk = π(2k+1)/2`` for the impermeable base,
``sin(kπ ζj)`` for the drained one, with eigenvalues ``ℓ = -(4/Δζ²) sin²(μ Δζ/2)`` — so the default scheme,
``exponential``, advances each mode exactly:

    a_k ← exp(z) a_k + dt φ1(z) s_k,      z = D ℓ_k dt,   φ1(z) = (e^z - 1)/z

This is exact in time for the frozen step (the only time error comes from coefficients changing between steps),
unconditionally stable, and monotone for any ``dt``: ``exp(t D L)`` of the M-matrix ``L`` is a non-negative matrix
whose row sums are ≤ 1, so no value leaves the range spanned by the initial and boundary values, and over the
impermeable base a profile decreasing in ζ stays decreasing (∂Δp/∂ζ obeys the same equation). The loading
and porosity sources are treated with the same exact ``φ1`` weight, which equals the explicit (forward-Euler)
increment ``dt s`` when diffusion is negligible, so undrained loading adds exactly ``ρ' g Δh`` at the base.
The cost is two dense ``(nz-1)²`` transforms per column and step (≈ 200 multiplications at the default 11 points),
against ≈ 8 nz for a tridiagonal solve; cheap at the sizes used here.

Why not backward Euler alone: it is stable and monotone, but first order, and at large steps it badly under-damps
the slow mode (one step of ``ΔTv = 1.39`` — 1000 times the explicit limit on 20 points — leaves the basal ratio
0.16 too high, and 100 times the limit is still 4–5 % off at ``Tv = 0.3–0.6``). Crank–Nicolson is second order but
its amplification factor tends to -1 for stiff modes: one step at 1000 times the limit flips the whole profile to
-0.39..-0.005 of the initial basal value, and at 100 times it is no longer monotone. BDF2 and
"θ = 1 then CN" only help once there are many steps per consolidation time, which is exactly what large steps do not
give. Backward Euler with one Thomas solve per column is kept as ``scheme="backward_euler"`` (code 1) for
comparison and for very long columns, where its O(nz) cost matters.

Basal flux over a step: for the exponential scheme ``out_flux`` is the exact average of the basal Darcy flux over
the step (the modal solution integrates in closed form, ``φ2(z) = (e^z - 1 - z)/z²``), so ``q dt`` is the volume per
plan area that left during the step, also when a node has just moved onto a screen and the flux is sharply peaked.
For backward Euler it is the end-of-step flux, which is the rate that scheme applies over the step. The gradient at
the base is the second-order one-sided difference ``(-3 Δp0 + 4 Δp1 - Δp2) / (2 Δζ h)``.

Units: pressures Pa, heights m, times s, ``cv`` m²/s, ``k`` m/s, densities kg/m³, flux m/s (m³ per m² per s).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np

from ._jit import kernel, parallel_kernel, prange
from .errors import InputError, check_finite_positive
from .robin import advance_robin, basal_gradient
from .robin import phi1 as _phi1
from .robin import phi2 as _phi2

EXPONENTIAL, BACKWARD_EULER = 0, 1
SCHEME_CODES = {"exponential": EXPONENTIAL, "backward_euler": BACKWARD_EULER}

MIN_POINTS, MAX_POINTS = 3, 1001
MAX_INITIAL_RATIO = 1.5
MAX_EXPONENT = 10.0
DRY_HEIGHT = 1e-9
"""Columns thinner than this (m) hold no material: the kernels empty them instead of dividing by h²."""

_WORK_ROWS = 2


# ---------------------------------------------------------------------------------------------------------------
# Public configuration
# ---------------------------------------------------------------------------------------------------------------

def _optional_positive(name: str, value):
    return None if value is None else check_finite_positive(name, value)


@dataclass(frozen=True, kw_only=True)
class PorePressure:
    """Configuration of the pore-pressure columns (docs/model.md §4, §5).

    Parameters
    ----------
    points : number of finite-difference points along depth, both ends included (3 ≤ points ≤ 1001).
    initial_ratio : pore-pressure ratio ``Ru = Δpb / (ρ' g h)`` at release, 0 ≤ Ru ≤ 1.5 (above 1 the base is
        liquefied from the start).
    consolidation_coefficient : ``cv`` (m²/s), > 0. When given it wins over the value the moduli and the drag law
        would give.
    stiffness : Young's modulus E (Pa), > 0; needs ``poisson_ratio``. Gives ``Kv = E / (3 (1 - 2ν))``.
    poisson_ratio : ν, 0 ≤ ν < 0.5; only with ``stiffness``.
    oedometer_modulus : Kv (Pa), > 0, instead of ``stiffness`` and ``poisson_ratio``.
    hydraulic_conductivity : Darcy's k (m/s), > 0: ``Cd = n² ρw g / k``.
    terminal_velocity : Anderson–Jackson terminal velocity VT (m/s), > 0; needs ``exponent``.
    exponent : Anderson–Jackson exponent m (-), 0 ≤ m ≤ 10: ``Cd = n (1-n)(ρs - ρw) g / (VT n^m)``.
    scheme : time integration of the columns, ``"exponential"`` (default, exact per step) or ``"backward_euler"``;
        see the module docstring.

    Without ``consolidation_coefficient`` a modulus (E and ν, or the oedometer modulus) and one drag law (k, or VT
    and m) are required. The drag law also gives the permeability that drives the flux through drainage screens.
    """

    points: int = 11
    initial_ratio: float = 0.0
    consolidation_coefficient: float | None = None
    stiffness: float | None = None
    poisson_ratio: float | None = None
    oedometer_modulus: float | None = None
    hydraulic_conductivity: float | None = None
    terminal_velocity: float | None = None
    exponent: float | None = None
    scheme: str = "exponential"

    def __post_init__(self):
        pts = self.points
        if isinstance(pts, bool) or not isinstance(pts, (int, np.integer)):
            raise InputError(f"points must be an integer in [{MIN_POINTS}, {MAX_POINTS}], got {pts!r}")
        if not MIN_POINTS <= int(pts) <= MAX_POINTS:
            raise InputError(f"points must lie in [{MIN_POINTS}, {MAX_POINTS}] (both column ends included), "
                             f"got {pts}")
        object.__setattr__(self, "points", int(pts))

        ru = check_finite_positive("initial_ratio (Ru)", self.initial_ratio, allow_zero=True)
        if ru > MAX_INITIAL_RATIO:
            raise InputError(f"initial_ratio (Ru) must lie in [0, {MAX_INITIAL_RATIO}], got {ru}")
        object.__setattr__(self, "initial_ratio", ru)

        if not isinstance(self.scheme, str) or self.scheme.lower() not in SCHEME_CODES:
            raise InputError(f"unknown pore-pressure scheme {self.scheme!r}; choose one of {sorted(SCHEME_CODES)}")
        object.__setattr__(self, "scheme", self.scheme.lower())

        for name, label in (("consolidation_coefficient", "consolidation_coefficient (cv, m2/s)"),
                            ("stiffness", "stiffness (E, Pa)"),
                            ("oedometer_modulus", "oedometer_modulus (Pa)"),
                            ("hydraulic_conductivity", "hydraulic_conductivity (k, m/s)"),
                            ("terminal_velocity", "terminal_velocity (VT, m/s)")):
            object.__setattr__(self, name, _optional_positive(label, getattr(self, name)))

        if self.poisson_ratio is not None:
            nu = check_finite_positive("poisson_ratio (nu)", self.poisson_ratio, allow_zero=True)
            if nu >= 0.5:
                raise InputError(f"poisson_ratio (nu) must lie in [0, 0.5), got {nu} "
                                 "(0.5 is incompressible: Kv would be infinite)")
            object.__setattr__(self, "poisson_ratio", nu)
        if self.exponent is not None:
            m = check_finite_positive("exponent (Anderson-Jackson m)", self.exponent, allow_zero=True)
            if m > MAX_EXPONENT:
                raise InputError(f"exponent (Anderson-Jackson m) must lie in [0, {MAX_EXPONENT}], got {m}")
            object.__setattr__(self, "exponent", m)

        # Moduli: E needs ν and vice versa; E+ν and the oedometer modulus are alternatives, not both.
        if (self.stiffness is None) != (self.poisson_ratio is None):
            missing = "poisson_ratio" if self.poisson_ratio is None else "stiffness"
            raise InputError(f"stiffness (E) and poisson_ratio (nu) go together; give {missing} as well "
                             "(or oedometer_modulus instead of both)")
        if self.stiffness is not None and self.oedometer_modulus is not None:
            raise InputError("give either stiffness and poisson_ratio or oedometer_modulus, not both")

        # Drag laws: Darcy (k) or Anderson-Jackson (VT, m), not both.
        if (self.terminal_velocity is None) != (self.exponent is None):
            missing = "exponent" if self.exponent is None else "terminal_velocity"
            raise InputError(f"the Anderson-Jackson drag needs terminal_velocity (VT) and exponent (m); "
                             f"give {missing} as well")
        if self.hydraulic_conductivity is not None and self.terminal_velocity is not None:
            raise InputError("give either hydraulic_conductivity (Darcy) or terminal_velocity and exponent "
                             "(Anderson-Jackson), not both")

        if self.consolidation_coefficient is None:
            missing = []
            if self.modulus is None:
                missing.append("a modulus (stiffness and poisson_ratio, or oedometer_modulus)")
            if self.drag_law is None:
                missing.append("a drag law (hydraulic_conductivity, or terminal_velocity and exponent)")
            if missing:
                raise InputError("pore pressure needs consolidation_coefficient (cv, m2/s) or else "
                                 + " and ".join(missing))

    # -- derived quantities ------------------------------------------------------------------------------------

    @property
    def scheme_code(self) -> int:
        return SCHEME_CODES[self.scheme]

    @property
    def modulus(self) -> float | None:
        """``Kv`` (Pa): the oedometer modulus, or ``E / (3 (1 - 2ν))``; ``None`` when neither was given."""
        if self.oedometer_modulus is not None:
            return self.oedometer_modulus
        if self.stiffness is not None:
            return self.stiffness / (3.0 * (1.0 - 2.0 * self.poisson_ratio))
        return None

    @property
    def drag_law(self) -> str | None:
        """``"darcy"``, ``"anderson_jackson"`` or ``None``."""
        if self.hydraulic_conductivity is not None:
            return "darcy"
        if self.terminal_velocity is not None:
            return "anderson_jackson"
        return None

    def drag_coefficient(self, porosity, solid_density, fluid_density, g=9.81):
        """Drag coefficient ``Cd`` (kg/(m³ s)) at porosity ``n`` (float or array, 0 < n < 1), from the drag law
        given (docs/model.md §4). Raises :class:`InputError` when no drag law was given."""
        n, rho_s, rho_w, g = _check_state(porosity, solid_density, fluid_density, g)
        law = self.drag_law
        if law == "darcy":
            return _as_result(n * n * rho_w * g / self.hydraulic_conductivity)
        if law == "anderson_jackson":
            if rho_s <= rho_w:
                raise InputError(f"the Anderson-Jackson drag needs solid_density > fluid_density, got "
                                 f"{rho_s} <= {rho_w}")
            vt, m = self.terminal_velocity, self.exponent
            return _as_result(n * (1.0 - n) * (rho_s - rho_w) * g / (vt * n ** m))
        raise InputError("no drag law given: set hydraulic_conductivity, or terminal_velocity and exponent")

    def permeability_k(self, porosity, solid_density, fluid_density, g=9.81):
        """Hydraulic conductivity ``k = n² ρw g / Cd`` (m/s) for either drag law. With only ``cv`` and a modulus
        given, ``k = cv ρw g / Kv`` (the Darcy relation read backwards)."""
        n, rho_s, rho_w, g = _check_state(porosity, solid_density, fluid_density, g)
        if self.drag_law is not None:
            cd = self.drag_coefficient(n, rho_s, rho_w, g)
            return _as_result(n * n * rho_w * g / cd)
        if self.modulus is not None:
            return _as_result(np.full_like(n, self.consolidation_coefficient * rho_w * g / self.modulus))
        raise InputError("the permeability needs a drag law (hydraulic_conductivity, or terminal_velocity and "
                         "exponent), or consolidation_coefficient together with a modulus")

    def cv(self, porosity, solid_density, fluid_density, g=9.81):
        """Consolidation coefficient ``cv`` (m²/s): the given ``consolidation_coefficient``, otherwise
        ``(Kv/α) n² / Cd`` with ``α = 1`` (docs/model.md §4). ``porosity`` may be a float or an array."""
        n, rho_s, rho_w, g = _check_state(porosity, solid_density, fluid_density, g)
        if self.consolidation_coefficient is not None:
            return _as_result(np.full_like(n, self.consolidation_coefficient))
        cd = self.drag_coefficient(n, rho_s, rho_w, g)
        return _as_result(self.modulus * n * n / cd)

    def to_dict(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None}


def _check_state(porosity, solid_density, fluid_density, g):
    n = np.asarray(porosity, dtype=float)
    if not np.all(np.isfinite(n)) or np.any(n <= 0.0) or np.any(n >= 1.0):
        raise InputError(f"porosity must lie in (0, 1), got {porosity!r}")
    rho_s = check_finite_positive("solid_density (kg/m3)", solid_density)
    rho_w = check_finite_positive("fluid_density (kg/m3)", fluid_density)
    g = check_finite_positive("g (m/s2)", g)
    return n, rho_s, rho_w, g


def _as_result(a):
    a = np.asarray(a, dtype=float)
    return float(a) if a.ndim == 0 else a


# ---------------------------------------------------------------------------------------------------------------
# Helpers for the kernels
# ---------------------------------------------------------------------------------------------------------------

def zeta_nodes(points: int) -> np.ndarray:
    """The ``points`` equally spaced ζ values of a column, 0 (base) to 1 (top)."""
    return np.linspace(0.0, 1.0, int(points))


def explicit_limit(h, cv, points):
    """Stability limit (s) of explicit (forward-Euler) diffusion on the column, ``0.5 (h/(nz-1))² / cv``; the
    implicit schemes here do not need it, it only measures how stiff a step is."""
    return _as_result(0.5 * (np.asarray(h, dtype=float) / (int(points) - 1)) ** 2 / np.asarray(cv, dtype=float))


def column_operators(points: int) -> tuple[np.ndarray, np.ndarray]:
    """Modal bases of the discrete ζ-Laplacian for the exponential scheme, computed once per ``points``.

    Returns ``(basis, eig)``:

    - ``basis[0]`` (rows = node j, columns = mode k, the leading ``N × N`` block, ``N = points-1``):
      ``cos(μk ζj)``, ``μk = π(2k+1)/2``, nodes 0..N-1 (impermeable base, ghost node, top fixed);
    - ``basis[1]``: its inverse, ``(2/N) wj cos(μk ζj)`` with ``w0 = 1/2``, ``wj = 1`` otherwise;
    - ``basis[2]`` (leading ``(N-1) × (N-1)`` block): ``sin(k π ζj)``, k = 1..N-1, nodes 1..N-1 (drained base);
    - ``basis[3]``: its inverse, ``(2/N) sin(k π ζj)``;
    - ``eig[0, :N]``, ``eig[1, :N-1]``: the eigenvalues ``-(4/Δζ²) sin²(μ Δζ/2)`` of the ζ-Laplacian
      (dimensionless; times ``cv/h²`` they are decay rates in 1/s).

    The unused tail of each block is zero. Backward Euler does not read them, but takes them to keep one kernel
    signature.
    """
    nz = int(points)
    if not MIN_POINTS <= nz <= MAX_POINTS:
        raise InputError(f"points must lie in [{MIN_POINTS}, {MAX_POINTS}], got {points}")
    n_seg = nz - 1
    dz = 1.0 / n_seg
    zeta = np.arange(nz) * dz
    basis = np.zeros((4, nz, nz))
    eig = np.zeros((2, nz))

    mu = 0.5 * math.pi * (2.0 * np.arange(n_seg) + 1.0)
    cosines = np.cos(np.outer(zeta[:n_seg], mu))
    weights = np.ones(n_seg)
    weights[0] = 0.5
    basis[0, :n_seg, :n_seg] = cosines
    basis[1, :n_seg, :n_seg] = (2.0 / n_seg) * (weights[:, None] * cosines).T
    eig[0, :n_seg] = -(4.0 / dz ** 2) * np.sin(0.5 * mu * dz) ** 2

    m = n_seg - 1
    kpi = math.pi * np.arange(1, m + 1)
    sines = np.sin(np.outer(zeta[1:n_seg], kpi))
    basis[2, :m, :m] = sines
    basis[3, :m, :m] = (2.0 / n_seg) * sines.T
    eig[1, :m] = -(4.0 / dz ** 2) * np.sin(0.5 * kpi * dz) ** 2
    return basis, eig


def column_work(n_nodes: int, points: int) -> np.ndarray:
    """Scratch array for :func:`step_columns`, shape ``(n_nodes, 2, points)``; each node uses only its own row,
    so the parallel loop needs no allocation and no locking."""
    return np.zeros((int(n_nodes), _WORK_ROWS, int(points)))


# ---------------------------------------------------------------------------------------------------------------
# Kernels
# ---------------------------------------------------------------------------------------------------------------

@kernel
def basal_darcy_flux(gradient, k, rho_w, g):
    """Darcy flux (m/s) out of the base of a column, ``q = (k / (ρw g)) ∂Δp/∂x3 |b``.

    ``gradient`` is ``∂Δp/∂x3`` at the base (Pa/m, x3 upward), ``k`` the hydraulic conductivity (m/s). Darcy's law
    for the fluid velocity is ``q3 = -(k/(ρw g)) ∂Δp/∂x3`` (x3 upward; the hydrostatic part of ``pw`` drives no
    flow), and the flux *out of the base* is the downward one, ``-q3``. Over a drained base the excess just above
    the base exceeds the base value ``-ρw g h_sat``, so the gradient is positive, fluid moves down and out, and
    ``q > 0``.
    """
    return k / (rho_w * g) * gradient


@kernel
def initial_columns(dp, h, rho_sub, g, ru):
    """Fill ``dp[i, :]`` (Pa) with the linear release profile ``Ru ρ' g h_i (1 - ζ)`` for the ``len(h)`` nodes
    (docs/model.md §5). ``h`` and ``ru`` (Ru, -) per node (m); ``rho_sub`` ρ' (kg/m³) and ``g`` (m/s²) scalars."""
    nz = dp.shape[1]
    dz = 1.0 / (nz - 1)
    for i in range(h.shape[0]):
        base = ru[i] * rho_sub * g * h[i]
        for j in range(nz):
            dp[i, j] = base * (1.0 - j * dz)
        dp[i, nz - 1] = 0.0


@kernel
def _column_mean(u, dz):
    """Trapezoid depth average of a column (Pa)."""
    nz = u.shape[0]
    s = 0.5 * (u[0] + u[nz - 1])
    for j in range(1, nz - 1):
        s += u[j]
    return s * dz


@kernel
def _advance_exponential(u, diff, dt, src_load, src_const, drained, base_value, basis, eig, a, abar):
    """Advance one column exactly over ``dt`` for frozen coefficients (see the module docstring).

    ``u`` (Pa, length nz) is updated in place; ``diff = cv/h²`` (1/s); the source is
    ``src_load (1 - ζ) + src_const`` (Pa/s). Returns ``∂Δp/∂ζ`` at the base averaged over the step (Pa) — zero
    for the impermeable base."""
    nz = u.shape[0]
    n_seg = nz - 1
    dz = 1.0 / n_seg
    if not drained:
        # Unknowns: nodes 0..N-1 (node N is the drained top, fixed at 0); cosine modes.
        for k in range(n_seg):
            ak = 0.0
            sk = 0.0
            for j in range(n_seg):
                w = basis[1, k, j]
                ak += w * u[j]
                sk += w * (src_load * (1.0 - j * dz) + src_const)
            z = diff * eig[0, k] * dt
            a[k] = math.exp(z) * ak + dt * _phi1(z) * sk
        for j in range(n_seg):
            v = 0.0
            for k in range(n_seg):
                v += basis[0, j, k] * a[k]
            u[j] = v
        u[n_seg] = 0.0
        return 0.0
    # Drained base: split off the linear steady state b (1 - ζ) between the two Dirichlet values, then sine modes
    # on the interior nodes 1..N-1 for the remainder.
    m = n_seg - 1
    b = base_value
    for k in range(m):
        ak = 0.0
        sk = 0.0
        for jj in range(m):
            j = jj + 1
            w = basis[3, k, jj]
            ak += w * (u[j] - b * (1.0 - j * dz))
            sk += w * (src_load * (1.0 - j * dz) + src_const)
        z = diff * eig[1, k] * dt
        a[k] = math.exp(z) * ak + dt * _phi1(z) * sk
        abar[k] = _phi1(z) * ak + dt * _phi2(z) * sk  # mode amplitude averaged over the step
    # Step-averaged values at nodes 1 and 2 for the basal gradient (node 2 is the top when nz = 3).
    ubar1 = b * (1.0 - dz)
    ubar2 = b * (1.0 - 2.0 * dz) if nz > 3 else 0.0
    for k in range(m):
        ubar1 += basis[2, 0, k] * abar[k]
        if nz > 3:
            ubar2 += basis[2, 1, k] * abar[k]
    for jj in range(m):
        j = jj + 1
        v = b * (1.0 - j * dz)
        for k in range(m):
            v += basis[2, jj, k] * a[k]
        u[j] = v
    u[0] = b
    u[n_seg] = 0.0
    return (-3.0 * b + 4.0 * ubar1 - ubar2) / (2.0 * dz)


@kernel
def _advance_backward_euler(u, diff, dt, src_load, src_const, drained, base_value, cp, rhs, bi):
    """Advance one column over ``dt`` with backward Euler (one Thomas solve). Same arguments and return value as
    :func:`_advance_exponential`, except that the returned basal gradient is the end-of-step one. ``bi`` > 0 with
    ``drained`` False is a semi-permeable base ``∂Δp/∂ζ = Bi (Δp0 - b)`` (:mod:`.robin`; its ghost node moves
    ``2 r Δζ Bi`` onto row 0's diagonal and ``2 r Δζ Bi b`` to its right-hand side); 0 the impermeable one."""
    nz = u.shape[0]
    n_seg = nz - 1
    dz = 1.0 / n_seg
    r = diff * dt / (dz * dz)
    diag = 1.0 + 2.0 * r
    j0 = 1 if drained else 0
    for j in range(j0, n_seg):
        rhs[j] = u[j] + dt * (src_load * (1.0 - j * dz) + src_const)
    if drained:
        rhs[1] += r * base_value  # the known base value moves to the right-hand side
    robin = bi > 0.0 and not drained
    diag0 = diag
    if robin:
        diag0 = diag + 2.0 * r * dz * bi
        rhs[0] += 2.0 * r * dz * bi * base_value
    # Forward sweep. Row j: lower -r, diagonal 1+2r, upper -r; the ghost node doubles the upper entry of row 0
    # (impermeable base); the top value 0 drops out of row N-1. Rows are diagonally dominant: no pivoting needed.
    upper0 = -r if drained else -2.0 * r
    cp[j0] = upper0 / diag0
    rhs[j0] = rhs[j0] / diag0
    for j in range(j0 + 1, n_seg):
        den = diag + r * cp[j - 1]
        cp[j] = -r / den
        rhs[j] = (rhs[j] + r * rhs[j - 1]) / den
    # Back substitution.
    u[n_seg] = 0.0
    u[n_seg - 1] = rhs[n_seg - 1]
    for j in range(n_seg - 2, j0 - 1, -1):
        u[j] = rhs[j] - cp[j] * u[j + 1]
    if robin:
        return basal_gradient(bi, dz, u[0] - base_value, u[0], u[1], u[2])
    if not drained:
        return 0.0
    u[0] = base_value
    return (-3.0 * u[0] + 4.0 * u[1] - u[2]) / (2.0 * dz)


class ColumnLoad(NamedTuple):
    """What loads and drains each column over a step (:func:`step_columns`); per-node arrays, at least ``n``
    long. Fields as :func:`step_columns` describes them."""

    h: np.ndarray
    dhdt: np.ndarray
    cv: np.ndarray
    rho_sub: np.ndarray
    hsat: np.ndarray
    k: np.ndarray
    dndt_term: np.ndarray
    drained: np.ndarray
    conductance: np.ndarray


@parallel_kernel
def step_columns(dp, n, dt, g, rho_w, load, out, work, ops):
    """Advance the columns of nodes ``0..n-1`` over ``dt`` (s), in parallel over nodes (docs/model.md §5, §6).

    Parameters (per-node arrays are indexed by node, at least ``n`` long)
    ----------
    dp : ``(n_nodes, nz)`` float64, excess pore pressure Δp (Pa), index 0 the base; updated in place.
    n : number of active nodes (rows) to advance.
    dt, g, rho_w : as below.
    load : a :class:`ColumnLoad` ``(h, dhdt, cv, rho_sub, hsat, k, dndt_term, drained, conductance)``.
    out : ``(out_base, out_mean, out_flux)``.
    work : as below.
    ops : ``(basis, eig, scheme)``.

    The fields:
    h : column height at the end of the step (m); columns below ``DRY_HEIGHT`` are emptied.
    dhdt : rate of height change over the step (m/s); loads the column undrained, ``ρ' g (dh/dt)(1 - ζ)``.
    cv : consolidation coefficient (m²/s), per node.
    dt : time step (s), scalar.
    rho_sub : submerged density ρ' = (1-n)(ρs - ρw) (kg/m³), per node.
    g : gravitational acceleration (m/s², bed-normal component if the caller carries slope factors), scalar.
    drained : bool per node, True over a drainage screen.
    conductance : the screen's conductance ``C = f k_s / d_s`` (1/s) per node, read where ``drained``: ``inf`` an
        ideal screen, a drained base ``Δp = -ρw g h_sat`` (Dirichlet); finite, a semi-permeable base
        ``∂Δp/∂ζ = Bi (Δp0 + ρw g h_sat)`` with ``Bi = C h / k`` (:mod:`.robin`, docs/model.md §6).
    rho_w : fluid density (kg/m³), scalar.
    hsat : saturated height above the base (m), per node (``h`` for a saturated column); used where drained.
    k : hydraulic conductivity (m/s) for the basal flux, per node.
    dndt_term : ``(Kv/α) (1/(1-n)) dn/dt`` (Pa/s) per node, the two-phase porosity term of docs/model.md §5; it is
        *subtracted* uniformly along depth, as the equation reads (compaction, dn/dt < 0, raises Δp). Zeros in
        the one-phase model.
    out_base : basal excess Δpb (Pa) after the step.
    out_mean : depth average Δp̄ (Pa) after the step (trapezoid rule over ζ).
    out_flux : Darcy flux out of the base (m/s, positive out, :func:`basal_darcy_flux`); 0 over an impermeable
        base. Step-averaged for the exponential scheme, end-of-step for backward Euler.
    work : scratch ``(n_nodes, 2, nz)`` from :func:`column_work`.
    basis, eig : from :func:`column_operators` (same ``nz``).
    scheme : ``EXPONENTIAL`` (0) or ``BACKWARD_EULER`` (1).
    """
    # by name and index, not by unpacking the tuples: unpacked here, the parallel loop advanced the columns wrongly
    # (the Terzaghi case 75 % off, numba 0.68.1; a small kernel unpacking a record of arrays did not reproduce it)
    h = load.h
    dhdt = load.dhdt
    cv = load.cv
    rho_sub = load.rho_sub
    hsat = load.hsat
    k = load.k
    dndt_term = load.dndt_term
    drained = load.drained
    conductance = load.conductance
    out_base = out[0]
    out_mean = out[1]
    out_flux = out[2]
    basis = ops[0]
    eig = ops[1]
    scheme = ops[2]
    nz = dp.shape[1]
    dz = 1.0 / (nz - 1)
    for i in prange(n):
        u = dp[i]
        hi = h[i]
        if hi <= DRY_HEIGHT:
            for j in range(nz):
                u[j] = 0.0
            out_base[i] = 0.0
            out_mean[i] = 0.0
            out_flux[i] = 0.0
            continue
        diff = cv[i] / (hi * hi)
        src_load = rho_sub[i] * g * dhdt[i]
        src_const = -dndt_term[i]
        is_drained = drained[i]
        base_value = -rho_w * g * hsat[i]
        # an ideal screen keeps the Dirichlet base; a finite conductance gives the Robin one, Bi = C h / k
        robin = is_drained and conductance[i] < math.inf
        bi = conductance[i] * hi / k[i] if robin else 0.0
        if scheme == BACKWARD_EULER:
            grad_zeta = _advance_backward_euler(u, diff, dt, src_load, src_const, is_drained and not robin,
                                                base_value, work[i, 0], work[i, 1], bi)
        elif robin:
            grad_zeta = advance_robin(u, diff, dt, src_load, src_const, bi, base_value, work[i, 0], work[i, 1])
        else:
            grad_zeta = _advance_exponential(u, diff, dt, src_load, src_const, is_drained, base_value,
                                             basis, eig, work[i, 0], work[i, 1])
        out_base[i] = u[0]
        out_mean[i] = _column_mean(u, dz)
        # ∂Δp/∂x3 = (1/h) ∂Δp/∂ζ
        out_flux[i] = basal_darcy_flux(grad_zeta / hi, k[i], rho_w, g) if is_drained else 0.0
