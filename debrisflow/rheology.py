"""Basal laws (docs/model.md §4.1) and their implicit update of a node's speed (docs/model.md §4.2).

Each law gives the basal shear stress ``τb`` against the node's speed ``s`` along the bed. The stepper first adds
every other force over the step to get a trial speed ``s*``, then solves

    s = s* - dt τb(s) / (ρ h)            (implicit in s; a node whose resistance over the step exceeds s* stops)

so friction and yield stress stop a node exactly instead of reversing it, and a deposit stays put: at rest a node
only moves when the driving acceleration exceeds the static resistance (Coulomb: ``σ'b tan φ/(ρ h)``; a yield
stress: ``τy/(ρ h)``), the static criterion of docs/model.md §4.2. The obstacle drag of resistance areas,
``drag · s²``, enters the same equation (docs/model.md §4.5).

The laws are one table, :data:`LAWS`: one :class:`BasalLaw` per law with its name, aliases, integer code, its
parameters (:class:`Parameter`: unit and valid range), the values it hands the kernels and its speed-update kernel.
Everything else derives from it: the keywords and the validation of :class:`Rheology`, the width of the kernels'
rheology table (:data:`ROW_WIDTH`), the one dispatch by code (:func:`implicit_speed`), the law table of
docs/model.md §4.1 (:func:`law_table`) and the laws and keys of a scene's ``[material]`` section (``hazard``).

A new law is one :class:`BasalLaw` entry in :data:`LAWS`, one kernel with the signature of
:func:`frictionless_speed` (an ``inline_kernel``, as the others: the kicks call it per node), and one branch in
:func:`implicit_speed`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, make_dataclass

from ._jit import inline_kernel, kernel
from .errors import InputError

# ---------------------------------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Parameter:
    """One parameter of a basal law: its keyword (of :class:`Rheology` and of a scene's ``[material]``), symbol,
    unit, meaning and valid range ``low .. high`` (each end open or closed; ``high = inf`` closed admits ``inf``).
    ``optional`` parameters may be left unset (``None``)."""

    name: str
    symbol: str
    unit: str
    meaning: str
    low: float = 0.0
    high: float = math.inf
    low_open: bool = False
    high_open: bool = True
    optional: bool = False
    note: str = ""

    @property
    def range_text(self) -> str:
        """The valid range as text: ``> 0``, ``>= 0``, ``(0, 90)``."""
        if math.isinf(self.high):
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"

    def problem(self, value) -> str | None:
        """What is wrong with ``value`` for this parameter (``"must be > 0, got -1.0"``), or None."""
        if isinstance(value, bool):
            return f"must be a number, got {value!r}"
        try:
            v = float(value)
        except (TypeError, ValueError):
            return f"must be a number, got {value!r}"
        if math.isnan(v):
            return "is NaN; give a finite value"
        if math.isinf(v) and not (v > 0 and math.isinf(self.high) and not self.high_open):
            return "is infinite; give a finite value"
        below = v <= self.low if self.low_open else v < self.low
        above = v >= self.high if self.high_open else v > self.high
        if below or above:
            return f"must be {self.range_text}, got {v}" if math.isinf(self.high) else \
                f"must lie in {self.range_text}, got {v}"
        return None

    def check(self, value) -> float:
        """``float(value)``, or an :class:`InputError` naming the parameter, its unit and its range."""
        problem = self.problem(value)
        if problem:
            raise InputError(f"{self.name} ({self.meaning}, {self.unit}) {problem}")
        return float(value)


FRICTION_ANGLE = Parameter("friction_angle", "φb", "°", "basal friction angle", low=0.0, high=90.0, low_open=True)
TURBULENCE = Parameter("turbulence", "ξ", "m/s²", "Voellmy turbulence coefficient", low=0.0, low_open=True,
                       high_open=False, optional=True, note="unset leaves the term out")
VISCOSITY = Parameter("viscosity", "μ", "Pa s", "dynamic viscosity")
YIELD_STRESS = Parameter("yield_stress", "τy", "Pa", "yield stress")
CONSISTENCY = Parameter("consistency", "K", "Pa sⁿ", "consistency", low=0.0, low_open=True)
FLOW_INDEX = Parameter("flow_index", "n", "-", "flow index", low=0.0, low_open=True,
                       note="below 1 shear-thinning; 1 is Bingham with μ = K")


# ---------------------------------------------------------------------------------------------------------------
# The laws' kernels: one per law, each the implicit speed update of docs/model.md §4.2 with that law's τb
# ---------------------------------------------------------------------------------------------------------------
# Every law's kernel takes (rh, r, s, dt, h, density, normal_stress, g, drag): its parameters are row r of the
# rheology table rh (column 0 the law's code, then the values of BasalLaw.row), s > 0 the trial speed (m/s), dt
# (s), h the height (m), density (kg/m³; density x h is the inertia per bed area), normal_stress σ'b (Pa, >= 0),
# g (m/s²) and the resistance areas' drag (1/m, >= 0; with drag = 0 each law takes the arithmetic it took before
# drag existed, bit for bit). Each returns the speed after the step, in [0, s].

@inline_kernel
def frictionless_speed(rh, r, s, dt, h, density, normal_stress, g, drag):
    """``τb = 0``: the speed is the trial speed, less the drag ``dt · drag · s²`` solved implicitly (m/s)."""
    if drag > 0.0:
        return _quadratic_root(dt * drag, s)
    return s


@inline_kernel
def newtonian_speed(rh, r, s, dt, h, density, normal_stress, g, drag):
    """``τb = 3 μ s / h`` (thesis 3.9; the depth average of a Newtonian layer's parabolic profile), linear in
    ``s``: ``s = s* / (1 + 3 μ dt / (ρ h²))`` (m/s). Row: ``(code, μ)``."""
    viscosity = rh[r, 1]
    rho_h = density * h
    lin = 1.0 + 3.0 * viscosity * dt / (rho_h * h)
    if drag > 0.0:
        # dt drag s² + lin s - s* = 0
        return _quadratic_root(dt * drag / lin, s / lin)
    return s / lin


@inline_kernel
def bingham_speed(rh, r, s, dt, h, density, normal_stress, g, drag):
    """Bingham (thesis 3.15): ``τb`` the root ``≥ τy`` of ``2 τb³ - (3 τy + 6 μ s/h) τb² + τy³ = 0``, the exact
    depth average of a Bingham layer's steady profile (a sheared layer under a plug). Parametrised by the stress,
    the speed is explicit, ``s(τ) = h/(6 μ) (2 τ - 3 τy + τy³/τ²)``, and ``s(τ) + dt τ/(ρ h) - s* = 0`` is convex
    and increasing in ``τ``: Newton from an upper bound converges monotonically (m/s). Row: ``(code, μ, τy)``."""
    viscosity = rh[r, 1]
    yield_stress = rh[r, 2]
    rho_h = density * h
    if s <= dt * yield_stress / rho_h:
        return 0.0
    if viscosity <= 0.0:
        if drag > 0.0:
            return _quadratic_root(dt * drag, s - dt * yield_stress / rho_h)
        return s - dt * yield_stress / rho_h
    ty = yield_stress
    c = h / (6.0 * viscosity)
    tau = rho_h * s / dt  # here s(τ) ≥ 0, so the residual is ≥ 0: an upper bound
    if tau < ty:
        tau = ty
    for _ in range(80):
        if ty > 0.0:
            sv = c * (2.0 * tau - 3.0 * ty + ty ** 3 / (tau * tau))
            dsv = c * (2.0 - 2.0 * ty ** 3 / (tau ** 3))
        else:
            sv = c * 2.0 * tau
            dsv = 2.0 * c
        res = sv + dt * tau / rho_h - s
        dres = dsv + dt / rho_h
        if drag > 0.0:
            # s(τ)² is convex and increasing too: Newton from above still decreases monotonically onto the root
            res += dt * drag * sv * sv
            dres += 2.0 * dt * drag * sv * dsv
        step = res / dres
        tau -= step
        if tau < ty:
            tau = ty
        if abs(step) <= 1e-13 * (tau + 1e-300):
            break
    out = s - dt * tau / rho_h
    if drag > 0.0:
        out = c * (2.0 * tau - 3.0 * ty + ty ** 3 / (tau * tau)) if ty > 0.0 else 2.0 * c * tau
    return out if out > 0.0 else 0.0


@inline_kernel
def frictional_speed(rh, r, s, dt, h, density, normal_stress, g, drag):
    """Coulomb / Voellmy (thesis 3.16): ``τb = σ'b tan φb + ρ g s² / ξ``, with ``σ'b = ρ_b g_n h - Δpb ≥ 0``
    (docs/model.md §4.1). Quadratic in ``s``: ``a s² + s - b = 0`` with ``b = s* - dt σ'b tan φb / (ρ h)`` (the
    node stops when ``b ≤ 0``) and ``a = dt g / (ξ h)`` (+ ``dt drag``) (m/s). Row: ``(code, tan φb, 1/ξ)``."""
    tan_phi = rh[r, 1]
    inv_xi = rh[r, 2]
    rho_h = density * h
    b = s - dt * normal_stress * tan_phi / rho_h
    if b <= 0.0:
        return 0.0
    a = dt * g * inv_xi / h
    if drag > 0.0:
        a += dt * drag  # the Voellmy term and the drag are both quadratic in s
    if a <= 0.0:
        return b
    # a s² + s - b = 0, the positive root written so that it stays accurate when a b is small.
    return 2.0 * b / (1.0 + math.sqrt(1.0 + 4.0 * a * b))


@kernel
def _quadratic_root(a, b):
    """The root in [0, b] of ``a s² + s - b = 0`` (a > 0, m/s), written so that it stays accurate when a b is
    small; 0 for b ≤ 0."""
    if b <= 0.0:
        return 0.0
    return 2.0 * b / (1.0 + math.sqrt(1.0 + 4.0 * a * b))


@kernel
def bingham_stress(speed, h, viscosity, yield_stress):
    """Basal shear stress (Pa) of a Bingham layer of height h (m) moving at ``speed`` (m/s): the root ≥ τy of
    ``2 τ³ - (3 τy + 6 μ s/h) τ² + τy³ = 0`` (docs/model.md §4.1), by Newton's method from above (the cubic is
    convex past its larger root, so the iterates decrease monotonically onto it)."""
    if yield_stress <= 0.0:
        return 3.0 * viscosity * speed / h
    b = 3.0 * yield_stress + 6.0 * viscosity * speed / h
    tau = max(b / 2.0, yield_stress)  # above the larger root: Newton then decreases onto it
    for _ in range(60):
        f = 2.0 * tau ** 3 - b * tau ** 2 + yield_stress ** 3
        df = 6.0 * tau ** 2 - 2.0 * b * tau
        if df <= 0.0:
            break
        step = f / df
        tau -= step
        if abs(step) <= 1e-12 * tau:
            break
    return max(tau, yield_stress)


@kernel
def herschel_bulkley_velocity(tau, h, yield_stress, consistency, flow_index):
    """Depth-averaged speed (m/s) of a Herschel–Bulkley layer of height ``h`` (m) in steady uniform flow whose basal
    shear stress is ``tau`` (Pa) (docs/model.md §4.1.1). With ``τ(z) = τb (1 - z/h)`` over the depth and
    ``τ = τy + K (du/dz)^n`` where it exceeds ``τy``, the profile integrates to, with ``m = 1/n``,

        U(τb) = h (τb - τy)^(m+1) ((m+1) τb + τy) / ((m+1) (m+2) K^m τb²)     (τb > τy; 0 otherwise)

    (``n = 1``: Bingham's ``h/(6 μ) (2 τb - 3 τy + τy³/τb²)``; ``τy = 0``: ``h (τb/K)^m / (m+2)``; the uniform
    flow of Huang and García 1998). The power is taken of the basal shear rate ``((τb - τy)/K)^m`` (1/s), so it
    overflows to inf only where the speed does."""
    x = tau - yield_stress
    if x <= 0.0:
        return 0.0
    m = 1.0 / flow_index
    rate = (x / consistency) ** m
    return h * rate * x * ((m + 1.0) * tau + yield_stress) / ((m + 1.0) * (m + 2.0) * tau * tau)


@kernel
def _hb_slope(u, tau, yield_stress, flow_index):
    """``dU/dτb`` (m/(s Pa)) of :func:`herschel_bulkley_velocity` at ``τb = tau > τy`` where it is ``u``:
    ``U ((m+1)/(τb - τy) + (m+1)/((m+1) τb + τy) - 2/τb)``."""
    m1 = 1.0 / flow_index + 1.0
    return u * (m1 / (tau - yield_stress) + m1 / (m1 * tau + yield_stress) - 2.0 / tau)


@kernel
def _hb_upper_bound(speed, h, yield_stress, consistency, flow_index):
    """A stress (Pa) at which the Herschel–Bulkley speed is at least ``speed`` (m/s):
    ``max(2 τy, 2 K (2 (m+2) s/h)^n)``. Above ``2 τy``, ``τb - τy ≥ τb/2`` gives
    ``U(τb) ≥ h (τb/(2K))^m / (2 (m+2))``, which is ``s`` there."""
    m = 1.0 / flow_index
    return max(2.0 * yield_stress, 2.0 * consistency * (2.0 * (m + 2.0) * speed / h) ** flow_index)


@kernel
def _hb_root(target, a, d, h, yield_stress, consistency, flow_index, lo, hi):
    """The stress ``τ`` (Pa) in ``[lo, hi]`` where ``U(τ) + a τ + d U(τ)² = target``, ``U`` the Herschel–Bulkley
    speed (:func:`herschel_bulkley_velocity`): increasing in ``τ``, below ``target`` at ``lo`` and not below it at
    ``hi``. Newton's method from ``hi``, safeguarded by bisection (Press et al.'s ``rtsafe``): a bisection whenever
    a Newton step would leave the bracket or would not halve the step before last, as it would not for a steep
    power (small n) far above the root, or for an overflowed speed."""
    tau = hi
    dx_old = hi - lo
    dx = dx_old
    for _ in range(200):
        u = herschel_bulkley_velocity(tau, h, yield_stress, consistency, flow_index)
        f = u + a * tau + d * u * u - target
        if f > 0.0:
            hi = tau
        elif f < 0.0:
            lo = tau
        else:
            return tau
        du = _hb_slope(u, tau, yield_stress, flow_index) if tau > yield_stress else 0.0
        df = du + a + 2.0 * d * u * du
        newton = tau - f / df
        dx_old, dx = dx, tau - newton
        if not (lo < newton < hi) or abs(2.0 * f) > abs(dx_old * df):
            dx = 0.5 * (hi - lo)
            tau = lo + dx
        else:
            tau = newton
        if abs(dx) <= 1e-15 * tau:
            return tau
    return tau


@kernel
def herschel_bulkley_stress(speed, h, yield_stress, consistency, flow_index):
    """Basal shear stress (Pa) of a Herschel–Bulkley layer of height ``h`` (m) moving at the depth-averaged speed
    ``speed`` (m/s): the inverse of :func:`herschel_bulkley_velocity` (``τy`` at rest), on the bracket
    ``[τy, _hb_upper_bound]`` (docs/model.md §4.1.1)."""
    if speed <= 0.0:
        return yield_stress
    hi = _hb_upper_bound(speed, h, yield_stress, consistency, flow_index)
    return _hb_root(speed, 0.0, 0.0, h, yield_stress, consistency, flow_index, yield_stress, hi)


@inline_kernel
def herschel_bulkley_speed(rh, r, s, dt, h, density, normal_stress, g, drag):
    """Herschel–Bulkley (docs/model.md §4.1.1): ``τb`` the stress whose steady uniform depth-averaged speed
    (:func:`herschel_bulkley_velocity`, the exact integral of ``τ = τy + K (du/dz)^n`` over the depth, as the
    Bingham law takes its cubic) is ``s``. Solved on the stress as Bingham is: the node stops when
    ``s* ≤ dt τy/(ρ h)``; otherwise ``F(τ) = U(τ) + dt τ/(ρ h) + dt drag U(τ)² - s*`` is increasing on
    ``[τy, min(ρ h s*/dt, _hb_upper_bound(s*))]``, negative at the left end and not negative at the right, and
    :func:`_hb_root` finds its root; then ``s = s* - dt τb/(ρ h) - dt drag U²`` (m/s). Row: ``(code, τy, K, n)``."""
    ty = rh[r, 1]
    k = rh[r, 2]
    n = rh[r, 3]
    rho_h = density * h
    if s <= dt * ty / rho_h:
        return 0.0
    hi = min(rho_h * s / dt, _hb_upper_bound(s, h, ty, k, n))
    tau = _hb_root(s, dt / rho_h, dt * drag, h, ty, k, n, ty, hi)
    out = s - dt * tau / rho_h
    if drag > 0.0:
        u = herschel_bulkley_velocity(tau, h, ty, k, n)
        out -= dt * drag * u * u
    return min(max(out, 0.0), s)

# ---------------------------------------------------------------------------------------------------------------
# The table of laws
# ---------------------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class BasalLaw:
    """One basal law: its ``name`` and ``aliases`` (what ``Rheology(law=...)`` and a scene's ``[material] law``
    accept), its integer ``code`` (column 0 of its row of the kernels' rheology table, the key of the dispatch in
    :func:`implicit_speed`), its ``parameters``, ``stress`` (``τb`` as text for the docs' table), ``row`` (the
    values its kernel reads after the code, from the checked parameters), ``speed`` (its kernel), ``rule`` (a
    check between its parameters: a message, or None) and ``section`` (its docs/model.md section)."""

    name: str
    code: int
    parameters: tuple[Parameter, ...]
    stress: str
    row: Callable[[dict], tuple[float, ...]]
    speed: Callable
    aliases: tuple[str, ...] = ()
    rule: Callable[[dict], str | None] | None = None
    section: str = "§4.1"

    @property
    def names(self) -> tuple[str, ...]:
        return (self.name, *self.aliases)


def _inverse_or_zero(value):
    return 0.0 if value is None or math.isinf(value) else 1.0 / value


def _bingham_rule(p: dict) -> str | None:
    if p["viscosity"] == 0.0 and p["yield_stress"] == 0.0:
        return "bingham with viscosity 0 and yield_stress 0 is frictionless; say so instead"
    return None


FRICTIONLESS, NEWTONIAN, BINGHAM, FRICTIONAL, HERSCHEL_BULKLEY = 0, 1, 2, 3, 4

#: The basal laws, in code order (``LAWS[code].code == code``).
LAWS: tuple[BasalLaw, ...] = (
    BasalLaw("frictionless", FRICTIONLESS, (), "0", lambda p: (), frictionless_speed),
    BasalLaw("newtonian", NEWTONIAN, (VISCOSITY,), "3 μ s / h", lambda p: (p["viscosity"],), newtonian_speed),
    BasalLaw("bingham", BINGHAM, (YIELD_STRESS, VISCOSITY),
             "root τb ≥ τy of 2 τb³ - (3 τy + 6 μ s/h) τb² + τy³ = 0",
             lambda p: (p["viscosity"], p["yield_stress"]), bingham_speed, rule=_bingham_rule),
    BasalLaw("frictional", FRICTIONAL, (FRICTION_ANGLE, TURBULENCE), "σ'b tan φb + ρ g s² / ξ",
             lambda p: (math.tan(math.radians(p["friction_angle"])), _inverse_or_zero(p["turbulence"])),
             frictional_speed, aliases=("voellmy", "coulomb")),
    BasalLaw("herschel_bulkley", HERSCHEL_BULKLEY, (YIELD_STRESS, CONSISTENCY, FLOW_INDEX),
             "root τb ≥ τy of U(τb) = s, U the steady uniform speed of τ = τy + K (du/dz)^n",
             lambda p: (p["yield_stress"], p["consistency"], p["flow_index"]), herschel_bulkley_speed,
             section="§4.1.1"),
)


def _parameters(laws) -> tuple[Parameter, ...]:
    out: dict[str, Parameter] = {}
    for law in laws:
        for p in law.parameters:
            if out.setdefault(p.name, p) is not p:
                raise ImportError(f"two basal-law parameters are named {p.name!r}: declare it once and share it")
    return tuple(out.values())


def _law_codes(laws) -> dict[str, int]:
    codes: dict[str, int] = {}
    for k, law in enumerate(laws):
        if law.code != k:
            raise ImportError(f"basal law {law.name!r} has code {law.code} at position {k} of LAWS")
        for name in law.names:
            if codes.setdefault(name, law.code) != law.code:
                raise ImportError(f"two basal laws are named {name!r}")
    return codes


#: Every parameter of every law, once each (the keywords of :class:`Rheology`).
PARAMETERS: tuple[Parameter, ...] = _parameters(LAWS)
#: Law name or alias -> code.
LAW_CODES: dict[str, int] = _law_codes(LAWS)
#: Width of a row of the kernels' rheology table: the code, then the widest law's values.
ROW_WIDTH: int = 1 + max(len(law.row({p.name: 1.0 for p in law.parameters})) for law in LAWS)
#: The parameters configuration hashes (``config.config_hash``) have held from the start, set or not; a later
#: one enters a hash only when set, so adding a law leaves the hash of every configuration that does not use it.
_ALWAYS_HASHED = ("friction_angle", "turbulence", "viscosity", "yield_stress")


def law_named(name: str) -> BasalLaw:
    """The :class:`BasalLaw` of a name or alias (case-insensitive); :class:`InputError` for an unknown one."""
    code = LAW_CODES.get(name.lower()) if isinstance(name, str) else None
    if code is None:
        raise InputError(f"unknown rheology {name!r}; choose one of {sorted(LAW_CODES)}")
    return LAWS[code]


# ---------------------------------------------------------------------------------------------------------------
# Rheology: a law and its parameters
# ---------------------------------------------------------------------------------------------------------------

class _RheologyMethods:
    def __post_init__(self):
        law = law_named(self.law)
        object.__setattr__(self, "law", self.law.lower())
        taken = {p.name for p in law.parameters}
        for name in (p.name for p in PARAMETERS):
            if name not in taken and getattr(self, name) is not None:
                raise InputError(f"rheology {self.law!r} does not take {name}; remove it or change the law")
        values = {}
        for p in law.parameters:
            value = getattr(self, p.name)
            if value is None:
                if not p.optional:
                    raise InputError(f"rheology {self.law!r} needs {p.name} ({p.meaning} {p.symbol}, {p.unit}, "
                                     f"{p.range_text})")
            else:
                value = p.check(value)
                object.__setattr__(self, p.name, value)
            values[p.name] = value
        problem = law.rule(values) if law.rule is not None else None
        if problem:
            raise InputError(problem)

    @property
    def code(self) -> int:
        """The law's integer code (column 0 of its kernel row)."""
        return LAW_CODES[self.law]

    @property
    def basal_law(self) -> BasalLaw:
        return LAWS[self.code]

    def kernel_args(self) -> tuple:
        """The law's row of the kernels' rheology table: ``(code, *BasalLaw.row)``, padded with 0 to
        :data:`ROW_WIDTH`."""
        law = self.basal_law
        values = law.row({p.name: getattr(self, p.name) for p in law.parameters})
        return (self.code, *values, *(0.0,) * (ROW_WIDTH - 1 - len(values)))

    def to_dict(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None}


def _rheology_doc() -> str:
    lines = ["A basal law and its parameters (docs/model.md §4.1); the table :data:`LAWS` declares them.", "",
             "Parameters", "----------",
             "law : one of " + ", ".join(f"``{n}``" for law in LAWS for n in law.names) + "."]
    for p in PARAMETERS:
        users = ", ".join(law.name for law in LAWS if p in law.parameters)
        note = f"; {p.note}" if p.note else ""
        lines.append(f"{p.name} : {p.meaning} {p.symbol} ({p.unit}), {p.range_text}{note}; {users}.")
    return "\n".join(lines)


Rheology = make_dataclass(
    "Rheology",
    [("law", str, field(default="frictional"))]
    + [(p.name, "float | None", field(default=None, metadata={"omit_unset": p.name not in _ALWAYS_HASHED}))
       for p in PARAMETERS],
    bases=(_RheologyMethods,), frozen=True, kw_only=True,
    namespace={"__module__": __name__, "__qualname__": "Rheology", "__doc__": _rheology_doc()},
)


# ---------------------------------------------------------------------------------------------------------------
# The dispatch
# ---------------------------------------------------------------------------------------------------------------

@inline_kernel
def implicit_speed(code, rh, r, trial_speed, dt, h, density, normal_stress, g, drag=0.0):
    """Speed (m/s) after the basal stress of law ``code`` (parameters: row ``r`` of the rheology table ``rh``)
    acts implicitly over ``dt`` on a node of height ``h`` (m), density ``density`` (kg/m³) and basal effective
    normal stress ``normal_stress`` (Pa, σ'b ≥ 0), starting from the trial speed ``trial_speed`` reached by every
    other force: ``s = s* - dt τb(s)/(ρ h) - dt drag s²`` (docs/model.md §4.2). Returns 0 when the resistance over
    the step exceeds the trial speed (exact stop).

    ``drag`` (1/m, ≥ 0) is the resistance areas' obstacle drag (:mod:`debrisflow.resistance`): it only slows a
    node, never reverses it. The one place a law's code picks its kernel; an unknown code gives NaN, which the
    state's checks report."""
    s = trial_speed
    if s <= 0.0:
        return 0.0
    if code == FRICTIONAL:
        return frictional_speed(rh, r, s, dt, h, density, normal_stress, g, drag)
    if code == BINGHAM:
        return bingham_speed(rh, r, s, dt, h, density, normal_stress, g, drag)
    if code == NEWTONIAN:
        return newtonian_speed(rh, r, s, dt, h, density, normal_stress, g, drag)
    if code == FRICTIONLESS:
        return frictionless_speed(rh, r, s, dt, h, density, normal_stress, g, drag)
    if code == HERSCHEL_BULKLEY:
        return herschel_bulkley_speed(rh, r, s, dt, h, density, normal_stress, g, drag)
    return math.nan


# ---------------------------------------------------------------------------------------------------------------
# The docs' table
# ---------------------------------------------------------------------------------------------------------------

DOCS_START = "<!-- basal-laws:start (generated: python -m debrisflow.cli laws --docs) -->"
DOCS_END = "<!-- basal-laws:end -->"


def law_table() -> str:
    """The laws as the Markdown table of docs/model.md §4.1 (law and aliases, code, ``τb``, parameters)."""
    rows = ["| law | code | `τb` (Pa) | parameters | section |", "|---|---|---|---|---|"]
    for law in LAWS:
        names = ", ".join(f"`{n}`" for n in law.names)
        params = "; ".join(f"`{p.name}` {p.symbol} ({p.unit}, {p.range_text}"
                           + (f", optional: {p.note})" if p.optional else f"; {p.note})" if p.note else ")")
                           for p in law.parameters) or "-"
        rows.append(f"| {names} | {law.code} | `{law.stress}` | {params} | {law.section} |")
    return "\n".join(rows)


def update_docs(path) -> bool:
    """Rewrite the law table between the markers of the Markdown file ``path`` from :func:`law_table`; True if it
    changed."""
    from pathlib import Path

    path = Path(path)
    text = path.read_text(encoding="utf-8")
    start = text.index(DOCS_START) + len(DOCS_START)
    end = text.index(DOCS_END)
    new = text[:start] + "\n" + law_table() + "\n" + text[end:]
    if new != text:
        path.write_text(new, encoding="utf-8")
    return new != text


__all__ = ["BINGHAM", "FRICTIONAL", "FRICTIONLESS", "HERSCHEL_BULKLEY", "LAWS", "LAW_CODES", "NEWTONIAN",
           "PARAMETERS", "ROW_WIDTH", "BasalLaw", "Parameter", "Rheology", "bingham_stress", "herschel_bulkley_speed",
           "herschel_bulkley_stress", "herschel_bulkley_velocity", "implicit_speed", "law_named", "law_table"]
