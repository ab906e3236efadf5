"""Run configuration: frozen, keyword-only dataclasses grouped by concern, validated at construction.

Every error names the parameter and the allowed range. ``to_dict`` gives a plain, JSON/TOML-ready mapping, and
``config_hash`` a short hash of a whole configuration for results' attributes.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import InputError, check_finite_positive
from .rheology import Rheology

if TYPE_CHECKING:  # the feature modules import this one
    from .erosion import Erosion
    from .inflow import Inflow
    from .porepressure import PorePressure
    from .resistance import Resistance

G = 9.81
_NOT_HASHED = {"hashed": False}  # run control that does not change a result: left out of to_dict / config_hash


@dataclass(frozen=True, kw_only=True)
class Material:
    """The flowing material of the one-phase model (docs/model.md §1, §4).

    density : mixture density ρ (kg/m³), > 0.
    rheology : the basal law (:class:`Rheology`).
    basal_density : density that loads the base in the friction law, ρ_b (kg/m³): ρ for a dry flow (default),
        the submerged density ``ρ'`` for a saturated, drained one (docs/model.md §4). With pore pressure the base is
        loaded by ``ρ' = ρ - ρw`` and this is not used.
    porosity : fluid volume fraction n of a saturated mixture (0 < n < 1); needed with pore pressure.
    fluid_density : pore-fluid density ρw (kg/m³).
    """

    density: float = 2000.0
    rheology: Rheology = field(default_factory=lambda: Rheology(law="frictional", friction_angle=20.0))
    basal_density: float | None = None
    porosity: float | None = None
    fluid_density: float = 1000.0

    def __post_init__(self):
        object.__setattr__(self, "density", check_finite_positive("density (kg/m3)", self.density))
        if not isinstance(self.rheology, Rheology):
            raise InputError(f"rheology must be a debrisflow.Rheology, got {type(self.rheology).__name__}")
        if self.basal_density is not None:
            object.__setattr__(self, "basal_density",
                               check_finite_positive("basal_density (kg/m3)", self.basal_density))
        object.__setattr__(self, "fluid_density", check_finite_positive("fluid_density (kg/m3)", self.fluid_density))
        if self.porosity is not None:
            n = check_finite_positive("porosity", self.porosity)
            if n >= 1.0:
                raise InputError(f"porosity must lie in (0, 1), got {n}")
            object.__setattr__(self, "porosity", n)

    @property
    def loading_density(self) -> float:
        return self.density if self.basal_density is None else self.basal_density

    @property
    def solid_density(self) -> float | None:
        """Grain density ``ρs = (ρ - n ρw) / (1 - n)`` (kg/m³) of the saturated mixture; ``None`` without
        porosity."""
        if self.porosity is None:
            return None
        return (self.density - self.porosity * self.fluid_density) / (1.0 - self.porosity)


@dataclass(frozen=True, kw_only=True)
class TwoPhase:
    """The two-phase model's own parameters (docs/model.md §3, §6); the drag law and the skeleton stiffness come from
    :class:`~debrisflow.PorePressure`, the densities and the initial porosity from :class:`Material`.

    min_porosity : ``n_min`` (-), 0 ≤ n_min < porosity: the skeleton cannot pack tighter; fluid lost below it
        leaves the upper layer unsaturated (thesis eqs. 4.1–4.6). Default 0 (no bound).
    residual_saturation : ``Sr`` (-), 0 ≤ Sr < 1, of the unsaturated upper layer. Default 0 (dry).
    porosity_gradient : include the porosity-gradient terms ``(Fα/hα) ∇n`` of the full momentum equations
        (thesis eq. 2.41; ``sph.pressure_acceleration``, docs/model.md §3.2). Default False, and why: the equations
        assume small porosity gradients, but where the fluid runs ahead of the solid ``n`` jumps from ``n0`` to 1
        within one smoothing length, and there the term ``(½ g h²/hw) ∇n`` drives the fluid nodes without bound
        (on the seed's chapter-4 dam break faster than the ``2 sqrt(g h)`` that bounds a dam break). Available for
        smooth-porosity studies.
    porosity_rate : include the porosity term ``-(Kv/α)(1/(1-n)) dn/dt`` of docs/model.md §5 in the columns.
        Default False, and why: in the two-phase model ``n`` changes because fluid moves relative to the solid,
        and that flux is already the consolidation term; read as "extra dilatancy" it makes pore pressure fall
        where fluid gathers, which lowers ``Πw`` there and draws in more fluid — a positive feedback, stiff through
        ``Kv`` (≈ 1 MPa per unit porosity), that runs away on the chapter-4 dam break over a screen; without the
        term the run is stable and reproduces the seed's findings (``debrisflow verify``, case ``seed_chapter4``).
    """

    min_porosity: float = 0.0
    residual_saturation: float = 0.0
    porosity_gradient: bool = False
    porosity_rate: bool = False

    def __post_init__(self):
        n = check_finite_positive("min_porosity (n_min)", self.min_porosity, allow_zero=True)
        if n >= 1.0:
            raise InputError(f"min_porosity (n_min) must lie in [0, 1), got {n}")
        object.__setattr__(self, "min_porosity", n)
        sr = check_finite_positive("residual_saturation (Sr)", self.residual_saturation, allow_zero=True)
        if sr >= 1.0:
            raise InputError(f"residual_saturation (Sr) must lie in [0, 1), got {sr}")
        object.__setattr__(self, "residual_saturation", sr)
        object.__setattr__(self, "porosity_gradient", bool(self.porosity_gradient))
        object.__setattr__(self, "porosity_rate", bool(self.porosity_rate))


@dataclass(frozen=True, kw_only=True)
class Numerics:
    """Numerical parameters (docs/model.md §8).

    cfl : Courant number C of the signal speed, ``dt = C min_I ℓI / (sqrt(g hI) + aI)`` with ``aI`` the fastest
        approach speed of a neighbour of node I (Monaghan's signal velocity; ``stepper.stable_step``,
        docs/model.md §8.5), 0 < C <= 0.5; default 0.4. The bulk speed is not in it: a Lagrangian node carries its
        state with it. 0.4 is the longest step at which the verification cases keep the errors they have at
        smaller C.
    cell_crossing : the farthest a node moves across the plan in one step, as a fraction f of a DTM cell (the
        smaller of its sides) or of the node's smoothing length where that is longer; 0 < f <= 1. Keeps the
        bed slopes and curvatures a fast node samples resolved (``stepper.stable_step``, docs/model.md §8.5).
        Default 0.5: two samples per cell.
    bed_surface : the bed between the DTM's grid points (docs/model.md §1, §3.3). ``"bicubic"``: one surface, the
        bicubic patches through the grid elevations with their central-difference slopes, a node's slope and
        curvature that surface's derivatives, the bed's reaction applied as the turn of the velocity over each
        drift (``stepper.follow_bed``) and the step's bed-turning limit (``bed_turn``); a lone frictionless node
        keeps ``s²/2g + Z`` through kinks and past spikes. ``"bilinear"``: the central-difference slopes and
        curvatures interpolated bilinearly, the centripetal term sampled at the step's ends, no bed-turning limit
        (a lone node gains head through a kink the step strides across and beside a spike). The default is
        ``"bilinear"``: with ``"bicubic"`` the flows that meet a wall on a DTM (cases ``dam_overtopping``,
        ``dam_deflection``) leave their verification bounds — a wall as high as the free flow holds back a
        quarter of it — and the Kot case's map changes by a fifth (docs/model.md §8.10).
    bed_turn : the most the bed's slope may turn, ``|Δ∇Z|`` (-), over the plan distance a node moves in one step,
        on any path out of the cell it is in, 0 < β <= 1 (``terrain.crossing_reach``, ``stepper.stable_step``,
        docs/model.md §8.5). The step's limit that sees the bed's curvature: near a kink or a spike a node takes
        steps short enough to follow the bend, and one coming from a plane does not land in it from afar; on
        terrain curved no more than the DTM cell resolves it is not the binding limit. Default 0.5: a lone
        frictionless node keeps its head through a 30° kink to 0.005 m (0.02 m at 1, 0.002 m at 0.1) and loses
        0.5 m of 11.5 m passing beside a 20 m one-cell spike (0.9 m at 1, 0.1 m at 0.1), first order in β; on
        Kot (4.5 m) the maps move by 1 % between 0.3 and 1 while the steps halve from 0.5 to 1 and treble
        from 0.3 to 0.1.
    smoothing : κ in ``ℓ = κ sqrt(m / hv)`` (``κ m / hv`` in 1-D; docs/model.md §8.4), in [0.8, 3]. Default 1.2,
        about 18 neighbours on a hexagonal lattice: the cubic spline keeps the lattice a layer at rest starts
        from at rest there, and not at some larger κ.
    max_smoothing_growth : cap G on ℓ as a multiple of the release's median ℓ, >= 1 (docs/model.md §8.4); by
        default (``None``) ``100^(1/d)`` — 10 on the plan, 100 in a 1-D flume — the ℓ at which a node alone, at
        the release's median volume, sums by its own kernel to 1 % of the release's median height (``m σ/ℓ² =
        hv0 σ/(κ² G²)``). So ℓ follows the node spacing of a thinning front down to a hundredth of the release
        height (below it the node is a film that no map threshold sees), and a node thrown off the flow spreads
        its volume instead of painting a trail at a fixed height; a tighter cap makes a spread front's nodes lose
        contact and lag.
    min_smoothing_ratio : floor on ℓ as a multiple f of the release's median ℓ, 0 < f <= 1; default 0.25
        (docs/model.md §8.4). Where a deep pile compresses, ℓ follows the shrinking node spacing down to this
        floor, and the time step ``C ℓ / (sqrt(g h) + a)`` falls with it: a higher floor buys fewer steps at the
        price of smoothing the pile over more than its own node spacing (more neighbours per node, a lower peak
        height, which the intensity maps use); 0.25 keeps the peak height of deep piles converged with the
        spacing.
    normalise_heights : heights by the summation normalised near edges (thesis 2.67, ``sph.sum_heights``
        mode 2; docs/model.md §8.2), the default; ``False`` uses the plain sum and saves one neighbour pass. The
        default because the verification cases are as close either way and a dam-break front closer with it.
    dimension : 2 for flows on the plan (default); 1 for a flume along x (nodes on one line, 1-D kernel;
        volumes are then per unit width, m²), used by the 1-D reference cases.
    resort_interval : steps between permutations of the node rows into cell order (memory locality).
    artificial_viscosity : α of the SPH artificial viscosity (``sph.pressure_acceleration``,
        ``Π_IJ = -α c̄ μ_IJ / h̄``; docs/model.md §8.3), >= 0; default 0.1. It is the scheme's only shock
        capturing: a shock must dissipate energy (the Rankine–Hugoniot conditions), and too little dissipation
        leaves the surplus as grid-scale noise behind the shock, which pushes like an extra pressure (case
        ``stoker``, a known failure of the default). The default stays 0.1 because a larger α lets one more node
        past the wall of case ``dam_deflection`` than its bound allows.
    max_dt : upper bound of the time step (s).
    gravity : g (m/s²).
    split_ratio, split_height, split_generations, split_offset, split_ahead, split_reserve : node splitting at
        thin fronts (``refine.split_rows``, docs/model.md §8.11; on the plan, at the 1P level). A front node (none
        of its neighbours more than ``split_ahead`` ℓ ahead of it along its motion, 0.5; one behind it) wider than
        ``split_ratio`` times the release's median ℓ (>= 1, or 0 for never; default 1) and thinner than
        ``split_height`` times the release's median height (1) splits in two, its daughters ``± split_offset``
        ℓ apart along its velocity (0.25), down to the release's median volume halved ``split_generations``
        times (2: a quarter of it). A run keeps ``split_reserve`` (0.5) times its rows free for the daughters.
        Splitting brings the height at a dam break's thin front to the exact one as the spacing falls, which
        the front nodes' kernel tails alone do not; two generations, because more do not bring the front closer
        and leave thin trails of tiny nodes.
    merge_ratio, merge_volume : node merging in compressed piles (``refine.merge_rows``, 1P; docs/model.md
        §8.11): a flowing node narrower than ``merge_ratio`` (in [0, 1), 0 for never; default 0.7) times the
        release's median ℓ takes in its nearest flowing neighbour, the pair at most ``merge_volume`` (8) times the
        median volume, volume and momentum kept. Merging keeps the short ℓ of a compressed pile, and so its short
        time steps, from setting the cost of a whole run.
    """

    cfl: float = 0.4
    cell_crossing: float = 0.5
    bed_surface: str = "bilinear"
    bed_turn: float = 0.5
    smoothing: float = 1.2
    max_smoothing_growth: float | None = None
    min_smoothing_ratio: float = 0.25
    dimension: int = 2
    normalise_heights: bool = True
    resort_interval: int = 10
    artificial_viscosity: float = 0.1
    max_dt: float = 1.0
    gravity: float = G
    split_ratio: float = 1.0
    split_generations: int = 2
    split_offset: float = 0.25
    split_ahead: float = 0.5
    split_height: float = 1.0
    merge_ratio: float = 0.7
    merge_volume: float = 8.0
    split_reserve: float = 0.5

    @property
    def smoothing_growth(self) -> float:
        """The cap on ℓ in use, as a multiple of the release's median ℓ: ``max_smoothing_growth`` or its
        default ``100^(1/d)``."""
        if self.max_smoothing_growth is None:
            return 100.0 ** (1.0 / self.dimension)
        return self.max_smoothing_growth

    def __post_init__(self):
        c = check_finite_positive("cfl", self.cfl)
        if c > 0.5:
            raise InputError(f"cfl must lie in (0, 0.5], got {c}")
        f = check_finite_positive("cell_crossing", self.cell_crossing)
        if f > 1.0:
            raise InputError(f"cell_crossing must lie in (0, 1] (a fraction of a DTM cell), got {f}")
        object.__setattr__(self, "cell_crossing", f)
        if self.bed_surface not in ("bicubic", "bilinear"):
            raise InputError(f"bed_surface must be 'bicubic' or 'bilinear', got {self.bed_surface!r}")
        b = check_finite_positive("bed_turn", self.bed_turn)
        if b > 1.0:
            raise InputError(f"bed_turn must lie in (0, 1] (a change of the bed's slope), got {b}")
        object.__setattr__(self, "bed_turn", b)
        k = check_finite_positive("smoothing", self.smoothing)
        if not 0.8 <= k <= 3.0:
            raise InputError(f"smoothing must lie in [0.8, 3.0], got {k}")
        if self.dimension not in (1, 2):
            raise InputError(f"dimension must be 1 or 2, got {self.dimension!r}")
        if self.max_smoothing_growth is not None:
            grow = check_finite_positive("max_smoothing_growth", self.max_smoothing_growth)
            if grow < 1.0:
                raise InputError(f"max_smoothing_growth must be >= 1, got {grow}")
            object.__setattr__(self, "max_smoothing_growth", grow)
        floor = check_finite_positive("min_smoothing_ratio", self.min_smoothing_ratio)
        if floor > 1.0:
            raise InputError(f"min_smoothing_ratio must lie in (0, 1] (a fraction of the release's median "
                             f"smoothing length), got {floor}; give e.g. 0.25 (the default)")
        object.__setattr__(self, "min_smoothing_ratio", floor)
        if int(self.resort_interval) < 1:
            raise InputError(f"resort_interval must be >= 1, got {self.resort_interval}")
        object.__setattr__(self, "cfl", c)
        object.__setattr__(self, "smoothing", k)
        object.__setattr__(self, "resort_interval", int(self.resort_interval))
        object.__setattr__(self, "artificial_viscosity",
                           check_finite_positive("artificial_viscosity", self.artificial_viscosity, allow_zero=True))
        object.__setattr__(self, "max_dt", check_finite_positive("max_dt (s)", self.max_dt))
        object.__setattr__(self, "gravity", check_finite_positive("gravity (m/s2)", self.gravity))
        ratio = check_finite_positive("split_ratio", self.split_ratio, allow_zero=True)
        if 0.0 < ratio < 1.0:
            raise InputError(f"split_ratio must be 0 (no splitting) or >= 1 (a multiple of the release's median "
                             f"smoothing length), got {ratio}; give e.g. 1 (the default)")
        object.__setattr__(self, "split_ratio", ratio)
        if int(self.split_generations) != self.split_generations or not 0 <= int(self.split_generations) <= 20:
            raise InputError(f"split_generations must be a whole number in [0, 20], got {self.split_generations}")
        object.__setattr__(self, "split_generations", int(self.split_generations))
        eps = check_finite_positive("split_offset", self.split_offset)
        if eps > 1.0:
            raise InputError(f"split_offset must lie in (0, 1] (a fraction of the node's smoothing length), got "
                             f"{eps}; give e.g. 0.25 (the default)")
        object.__setattr__(self, "split_offset", eps)
        object.__setattr__(self, "split_ahead", check_finite_positive("split_ahead", self.split_ahead))
        object.__setattr__(self, "split_height", check_finite_positive("split_height", self.split_height))
        merge = check_finite_positive("merge_ratio", self.merge_ratio, allow_zero=True)
        if merge >= 1.0:
            raise InputError(f"merge_ratio must lie in [0, 1) (a fraction of the release's median smoothing "
                             f"length; 0: no merging), got {merge}; give e.g. 0.7 (the default)")
        object.__setattr__(self, "merge_ratio", merge)
        object.__setattr__(self, "merge_volume", check_finite_positive("merge_volume", self.merge_volume))
        object.__setattr__(self, "split_reserve", check_finite_positive("split_reserve", self.split_reserve,
                                                                        allow_zero=True))


@dataclass(frozen=True, kw_only=True)
class Output:
    """What a run records.

    snapshot_times : times (s) at which the node state is kept.
    maps : accumulate the hazard maps on the terrain grid (docs/model.md §9).
    arrival_threshold : flow height (m) whose first crossing defines the arrival time, > 0.
    progress : print a progress line to stderr while running.
    observer : ``observer(t, state)``, called at ``t = 0``, every ``observe_interval`` s of simulated time and at
        the end, with ``state`` a dict of 1-D arrays of the live nodes (``id, phase, x, y, vx, vy, speed, height,
        volume``; ``simulation.node_state_dict``) — copies, between compiled chunks, never inside the time-step
        loop. ``None``: no observer.
    observe_interval : simulated time between observations (s, > 0); ``None``: the end time.

    The observer does not change the result: it and its interval are not part of the configuration's hash.
    """

    snapshot_times: tuple[float, ...] = ()
    maps: bool = True
    arrival_threshold: float = 0.05
    progress: bool = False
    observer: Callable | None = field(default=None, metadata=_NOT_HASHED)
    observe_interval: float | None = field(default=None, metadata=_NOT_HASHED)

    def __post_init__(self):
        times = tuple(float(t) for t in self.snapshot_times)
        for t in times:
            if not math.isfinite(t) or t < 0:
                raise InputError(f"snapshot_times must be finite and >= 0, got {t}")
        object.__setattr__(self, "snapshot_times", tuple(sorted(times)))
        object.__setattr__(self, "arrival_threshold",
                           check_finite_positive("arrival_threshold (m)", self.arrival_threshold))


@dataclass(frozen=True, kw_only=True)
class Stopping:
    """When a run ends before ``end_time``.

    at_rest : stop when every node's speed is exactly zero (the implicit friction stops nodes exactly).
    kinetic_energy_fraction : stop when the kinetic energy has fallen below this fraction of its peak
        (0 disables), after the peak has been passed.
    max_steps : the most steps the run takes (status "step limit"), a whole number >= 0.

    The run's end time is :func:`~debrisflow.simulate`'s ``end_time``.
    """

    at_rest: bool = True
    kinetic_energy_fraction: float = 0.0
    max_steps: int = field(default=50_000_000, metadata=_NOT_HASHED)

    def __post_init__(self):
        f = check_finite_positive("kinetic_energy_fraction", self.kinetic_energy_fraction, allow_zero=True)
        if f >= 1.0:
            raise InputError(f"kinetic_energy_fraction must lie in [0, 1), got {f}")
        object.__setattr__(self, "kinetic_energy_fraction", f)
        steps = self.max_steps
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise InputError(f"max_steps must be a whole number >= 0, got {steps!r}")
        object.__setattr__(self, "max_steps", int(steps))


@dataclass(frozen=True, kw_only=True)
class ScreenDrainage:
    """How a drainage screen lets the pore fluid out (docs/model.md §6): in series with the debris column, a mesh and
    its filter cake of conductivity ``k_s`` over a thickness ``d_s``, open over a fraction ``f`` of the plan, pass
    ``q = f (k_s / d_s) pw,b / (ρw g)`` (m/s) for a basal pore pressure ``pw,b`` (Pa) above the outlet; the closed
    part passes nothing. The conductance ``C = f k_s / d_s`` (1/s) sets the base of the columns over the screen.

    open_fraction : f, 0 < f ≤ 1 (-).
    conductivity : k_s (m/s), ≥ 0; ``None`` an ideal screen, whose base is fully drained (``pw,b = 0``, the limit
        ``k_s / d_s → ∞``; then ``open_fraction`` must stay 1). 0 closes the screen: the base is impermeable.
    thickness : d_s (m), > 0, the screen and filter cake the conductivity acts over; required with
        ``conductivity``.
    clogging_depth : L_c (m), > 0, the clogging law's one parameter (docs/model.md §6.1): the open fraction falls
        as ``f = f0 exp(-V / (A L_c))`` with the fluid volume ``V`` (m³) drained through the screen so far, ``A``
        its plan area (m²) and ``f0 = open_fraction`` the clean screen's; ``None`` (or ``inf``) a screen that does
        not clog. Needs ``conductivity``.
    """

    open_fraction: float = 1.0
    conductivity: float | None = None
    thickness: float | None = None
    clogging_depth: float | None = field(default=None, metadata={"omit_unset": True})

    def __post_init__(self):
        f = check_finite_positive("open_fraction (f)", self.open_fraction)
        if f > 1.0:
            raise InputError(f"open_fraction (f) must lie in (0, 1], got {f}")
        object.__setattr__(self, "open_fraction", f)
        if self.clogging_depth is not None:
            lc = self.clogging_depth
            if isinstance(lc, bool) or not isinstance(lc, (int, float, np.floating, np.integer)) or not lc > 0:
                raise InputError(f"clogging_depth (L_c, m) must be a number > 0 (inf: no clogging), got {lc!r}")
            if self.conductivity is None:
                raise InputError("a clogging screen needs its conductivity (m/s) and thickness (m): an ideal screen "
                                 "(conductivity None) drains its whole base and has no open fraction to lose")
            # inf is the law's limit of a screen that never clogs: stored as None, so that it hashes as one
            object.__setattr__(self, "clogging_depth", None if math.isinf(lc) else float(lc))
        if self.conductivity is None:
            if f != 1.0:
                raise InputError("an open_fraction below 1 needs the screen's conductivity (m/s) and thickness (m): "
                                 "an ideal screen (conductivity None) drains its whole base")
            if self.thickness is not None:
                object.__setattr__(self, "thickness", check_finite_positive("thickness (d_s, m)", self.thickness))
            return
        k = check_finite_positive("conductivity (k_s, m/s)", self.conductivity, allow_zero=True)
        object.__setattr__(self, "conductivity", k)
        if self.thickness is None:
            raise InputError("a screen's conductivity (m/s) needs its thickness (d_s, m): give thickness=...")
        object.__setattr__(self, "thickness", check_finite_positive("thickness (d_s, m)", self.thickness))

    @property
    def ideal(self) -> bool:
        return self.conductivity is None

    @property
    def conductance(self) -> float:
        """``C = f k_s / d_s`` (1/s); ``inf`` for an ideal screen."""
        if self.conductivity is None:
            return math.inf
        return self.open_fraction * self.conductivity / self.thickness

    @property
    def clogs(self) -> bool:
        return self.clogging_depth is not None

    def to_dict(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None}


@dataclass(frozen=True, kw_only=True, eq=False)
class Physics:
    """What a run models besides the material (docs/model.md §2–§7): the model level and the features.

    model : the level (docs/model.md §2): ``"1P"``, ``"1P+pwp"``, ``"2P"``, ``"2P+pwp"``, ``"auto"`` (the cheapest
        level that gives the full model's answer, :mod:`~debrisflow.levels`) or ``None`` (``1P+pwp`` when
        ``pore_pressure`` is given, else ``1P``).
    path_length : the flow path's length (m), if known: it sets the propagation time of the ``auto`` choice.
    pore_pressure : a :class:`~debrisflow.PorePressure` (columns, drag law, stiffness; docs/model.md §5).
    two_phase : a :class:`TwoPhase`, the two-phase model's own parameters (docs/model.md §3).
    screens : a mask on the terrain grid, boolean or integer labels (0 none, k > 0 screen k; docs/model.md §6).
    screen_drainage : how the screens drain: ``None`` (every screen ideal, its base fully drained), one
        :class:`ScreenDrainage` for all, or a list of them, one per label 1.. (docs/model.md §6).
    rheologies : a list of :class:`~debrisflow.Rheology` giving release areas their own basal laws: node ``i``
        uses ``rheologies[nodes.rheology_index[i]]`` (``None``: every node ``material.rheology``).
    erosion : an :class:`~debrisflow.Erosion`, an erodible bed (Hungr's law, docs/model.md §7).
    resistance : a :class:`~debrisflow.Resistance`, the drag of resistance areas (docs/model.md §4.5).
    inflow : an :class:`~debrisflow.Inflow`, nodes fed in across entry lines while the run goes on
        (docs/model.md §4.6; several combined by ``Inflow.combine``).

    :func:`~debrisflow.simulate` checks the types and the combinations (a level needs its inputs; a grid must
    match the terrain) before anything runs.
    """

    model: str | None = None
    path_length: float | None = None
    pore_pressure: PorePressure | None = None
    two_phase: TwoPhase | None = None
    screens: np.ndarray | None = None
    screen_drainage: ScreenDrainage | list | None = None
    rheologies: list | None = None
    erosion: Erosion | None = None
    resistance: Resistance | None = None
    inflow: Inflow | None = None


def to_dict(obj) -> dict:
    """A dataclass (nested) as a plain dict of JSON-ready values. A field whose metadata says ``omit_unset`` is left
    out while it is ``None`` (a basal-law parameter added after hashes were first recorded: :mod:`.rheology`)."""
    if is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in fields(obj)
                if not f.name.startswith("_") and f.metadata.get("hashed", True)
                and not (f.metadata.get("omit_unset") and getattr(obj, f.name) is None)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    return obj


def config_hash(*objs) -> str:
    """A 12-hex-digit hash of configuration objects, stable across runs and machines."""
    blob = json.dumps([to_dict(o) for o in objs], sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:12]


__all__ = ["Material", "TwoPhase", "ScreenDrainage", "Numerics", "Output", "Stopping", "Physics", "to_dict", "config_hash"]
