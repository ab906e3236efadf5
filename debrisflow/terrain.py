"""Bed elevation on a regular grid, and its value, slope and curvature at node positions (docs/model.md §1, §8).

The grid holds elevations at points ``x = x0 + i dx``, ``y = y0 + j dy`` (``i`` the column, ``j`` the row, both
spacings positive, so row 0 is the southern edge). A node is on the terrain while it lies inside the grid's
cell-centred extent ``[x0 - dx/2, x0 + (nx - 1/2) dx]`` (same in y) and not over a nodata cell.

The bed is one surface: in each cell the bicubic Hermite patch through the grid elevations with their
central-difference slopes and cross derivative at the corners (``sample_point``), and a node's slope and curvature are
that patch's own derivatives, so gravity on the bed is the gradient of the elevation a node has (slopes
interpolated bilinearly from central differences are not, and a lone node moved by them gained head beside a
one-cell spike). The surface is C¹: elevation and slope are continuous across cell edges, the curvature may jump.
``crossing_reach`` maps how far a node may move in one step for the bed's slope to turn by a set amount (the
time step's bed-turning limit, docs/model.md §8.5).

``Terrain.with_wall`` raises the bed along a straight wall as a ``[dams]`` line does (``dam_raise``, the formula
both share; docs/model.md §9), for idealised cases with walls.

A direction may be periodic (for idealised verification cases: a strip that stands for a 1-D problem, a lake with
no shore). Then positions wrap with period ``nx dx`` (or ``ny dy``), and ``background_slope`` may add a constant
elevation gradient that the periodic grid cannot hold (an inclined plane that is periodic down the slope).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ._jit import inline_kernel, kernel
from .errors import InputError, check_finite_positive
from .records import Bed
from .sph import X, Y, Z, ZX, ZXX, ZXY, ZY, ZYY


@dataclass(frozen=True, eq=False)
class Terrain:
    """Bed elevation (m) on a regular grid.

    Parameters
    ----------
    elevation : 2-D array (ny, nx), m. Must be finite; mark cells outside the DTM with ``nodata_mask``.
    x0, y0 : coordinates of the grid point ``elevation[0, 0]`` (m).
    dx, dy : grid spacings (m), > 0. Rows go north (increasing y).
    nodata_mask : optional boolean (ny, nx), True where the DTM has no data; a node over such a cell leaves the
        terrain (its volume is reported, docs/model.md §8).
    periodic : (periodic in x, periodic in y).
    background_slope : constant (dZ/dx, dZ/dy) added to the grid's own gradient (periodic verification cases).
    """

    elevation: np.ndarray
    x0: float = 0.0
    y0: float = 0.0
    dx: float = 1.0
    dy: float = 1.0
    nodata_mask: np.ndarray | None = None
    periodic: tuple[bool, bool] = (False, False)
    background_slope: tuple[float, float] = (0.0, 0.0)
    _derived: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        z = np.asarray(self.elevation, dtype=np.float64)
        if z.ndim != 2 or z.shape[0] < 2 or z.shape[1] < 2:
            raise InputError(f"elevation must be a 2-D array of at least 2 x 2 points, got shape {z.shape}")
        dx = check_finite_positive("terrain dx (grid spacing in x, m)", self.dx)
        dy = check_finite_positive("terrain dy (grid spacing in y, m)", self.dy)
        for name in ("x0", "y0"):
            v = float(getattr(self, name))
            if not np.isfinite(v):
                raise InputError(f"terrain {name} must be finite, got {v}")
        mask = None
        if self.nodata_mask is not None:
            mask = np.asarray(self.nodata_mask, dtype=bool)
            if mask.shape != z.shape:
                raise InputError(f"nodata_mask shape {mask.shape} differs from elevation shape {z.shape}")
        bad = ~np.isfinite(z)
        if mask is not None:
            bad &= ~mask
        if bad.any():
            j, i = np.argwhere(bad)[0]
            raise InputError(
                f"elevation has {int(bad.sum())} NaN/inf value(s) (first at row {j}, column {i}); "
                "fill them and mark them in nodata_mask, or crop the DTM"
            )
        if mask is not None and mask.all():
            raise InputError("nodata_mask covers the whole terrain: no valid elevation")
        sx, sy = (float(s) for s in self.background_slope)
        if not (np.isfinite(sx) and np.isfinite(sy)):
            raise InputError(f"background_slope must be finite, got {self.background_slope}")
        object.__setattr__(self, "elevation", z)
        object.__setattr__(self, "dx", dx)
        object.__setattr__(self, "dy", dy)
        object.__setattr__(self, "x0", float(self.x0))
        object.__setattr__(self, "y0", float(self.y0))
        object.__setattr__(self, "nodata_mask", mask)
        object.__setattr__(self, "periodic", (bool(self.periodic[0]), bool(self.periodic[1])))
        object.__setattr__(self, "background_slope", (sx, sy))

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.elevation.shape

    @property
    def x(self) -> np.ndarray:
        """Grid point x coordinates (m)."""
        return self.x0 + self.dx * np.arange(self.shape[1])

    @property
    def y(self) -> np.ndarray:
        """Grid point y coordinates (m)."""
        return self.y0 + self.dy * np.arange(self.shape[0])

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the cell-centred extent (m)."""
        ny, nx = self.shape
        return (
            self.x0 - 0.5 * self.dx,
            self.x0 + (nx - 0.5) * self.dx,
            self.y0 - 0.5 * self.dy,
            self.y0 + (ny - 0.5) * self.dy,
        )

    # ------------------------------------------------------------------ derived grids
    def surface_grids(self) -> np.ndarray:
        """Stacked grids ``[Z, Zx, Zy, Zxx, Zxy, Zyy, valid]`` (ny, nx, 7), computed once and cached.

        Derivatives by second-order central differences (one-sided at non-periodic edges); ``valid`` is 1 over
        data cells, 0 over nodata.
        """
        if "grids" not in self._derived:
            z = self.elevation
            if self.nodata_mask is not None:
                z = _fill_nodata(z, self.nodata_mask)
            valid = np.ones_like(z) if self.nodata_mask is None else (~self.nodata_mask).astype(np.float64)
            out = np.empty(z.shape + (7,))
            self.fill_grids(z, valid, out)
            self._derived["grids"] = out
        return self._derived["grids"]

    def fill_grids(self, z: np.ndarray, valid: np.ndarray, out: np.ndarray) -> None:
        """Write ``[z, zx, zy, zxx, zxy, zyy, valid]`` of the bed ``z`` (m, finite) into ``out`` (ny, nx, 7): the
        elevation and its central differences at the grid points (``zxy`` the x-slopes differenced along y), the
        nodal data of the bicubic surface ``sample_point`` evaluates between them (docs/model.md §1). Used for the
        terrain itself and for a bed lowered by erosion (``z`` then the filled elevation minus the eroded
        depth)."""
        px, py = self.periodic
        zx = _derivative(z, self.dx, axis=1, periodic=px)
        zy = _derivative(z, self.dy, axis=0, periodic=py)
        out[..., 0] = z
        out[..., 1] = zx + self.background_slope[0]
        out[..., 2] = zy + self.background_slope[1]
        out[..., 3] = _derivative(zx, self.dx, axis=1, periodic=px)
        out[..., 4] = 0.5 * (_derivative(zx, self.dy, axis=0, periodic=py) + _derivative(zy, self.dx, axis=1, periodic=px))
        out[..., 5] = _derivative(zy, self.dy, axis=0, periodic=py)
        out[..., 6] = valid

    def kernel_args(self) -> tuple:
        """The plain values the kernels take: ``(grids, x0, y0, dx, dy, periodic_x, periodic_y, slope_x,
        slope_y)``."""
        return (self.surface_grids(), self.x0, self.y0, self.dx, self.dy, self.periodic[0], self.periodic[1],
                *self.background_slope)

    def bed_record(self, cell: float | None = None, reach: np.ndarray | None = None, cubic: bool = False) -> Bed:
        """The terrain as the kernels take it (``records.Bed``): ``cell`` (m) the crossing limit's cell (default
        the smaller side), ``reach`` the bed-turning limit's map (default none: infinite everywhere), ``cubic``
        the bicubic surface (``sample_point``; default the bilinear one, as ``Numerics.bed_surface``)."""
        grids, x0, y0, dx, dy, px, py, sx, sy = self.kernel_args()
        return Bed(grids, float(x0), float(y0), float(dx), float(dy), bool(px), bool(py), float(sx), float(sy),
                   bool(cubic), float(min(dx, dy) if cell is None else cell),
                   np.full(self.shape, np.inf) if reach is None else np.asarray(reach, dtype=np.float64))

    def sample(self, x, y, *, cubic: bool = False) -> dict[str, np.ndarray]:
        """Elevation, slope, curvature and validity at plan points ``(x, y)`` (m) on the bed surface
        (``sample_point``): with ``cubic`` the bicubic surface, its slope and curvature the surface's own
        derivatives; by default the grids interpolated bilinearly (``Numerics.bed_surface``, whose default is
        "bilinear")."""
        x = np.ascontiguousarray(x, dtype=np.float64).ravel()
        y = np.ascontiguousarray(y, dtype=np.float64).ravel()
        out = np.empty((x.size, 7))
        sample_surface(*self.kernel_args(), bool(cubic), x, y, out)
        names = ("elevation", "dzdx", "dzdy", "d2zdx2", "d2zdxdy", "d2zdy2", "valid")
        return {n: out[:, k] for k, n in enumerate(names)}

    def contains(self, x, y) -> np.ndarray:
        """True where a plan point is on the terrain: inside the extent (or periodic) and over data."""
        s = self.sample(x, y)
        return s["valid"] > 0.5

    @classmethod
    def inclined_plane(cls, *, slope_deg: float, length: float, width: float, spacing: float,
                       x0: float = 0.0, y0: float = 0.0, periodic_y: bool = False) -> "Terrain":
        """A plane falling in +x at ``slope_deg`` (Z = -(x - x0) tan slope), ``length`` by ``width`` metres."""
        nx = int(round(length / spacing)) + 1
        ny = int(round(width / spacing)) + 1 if not periodic_y else int(round(width / spacing))
        x = x0 + spacing * np.arange(nx)
        z = -(x - x0) * np.tan(np.radians(slope_deg))
        return cls(np.tile(z, (ny, 1)), x0=x0, y0=y0, dx=spacing, dy=spacing, periodic=(False, periodic_y))

    def with_wall(self, start, end, height: float, *, slope_deg: float = 60.0,
                  crest_width: float | None = None) -> "Terrain":
        """This terrain with a straight wall from plan point ``start`` to ``end`` (m): its crest ``height`` (m)
        above the ground along the segment, flanks at ``slope_deg``, raised as :func:`dam_raise` says (the same
        bed a ``[dams]`` line of :mod:`hazard.inputs.dams` gives). ``crest_width`` (m) defaults to, and is widened to,
        the cell diagonal. The ground along the segment is sampled on the bed surface every half cell, as the hazard
        layer does; beyond the segment's ends the wall ends in half cones."""
        height = check_finite_positive("wall height (m above ground)", height)
        if not 0.0 < float(slope_deg) < 90.0:
            raise InputError(f"wall slope_deg must lie in (0, 90) degrees, got {slope_deg}")
        (ax, ay), (bx, by) = (np.asarray(start, dtype=float), np.asarray(end, dtype=float))
        length = math.hypot(bx - ax, by - ay)
        if not length > 0.0:
            raise InputError(f"wall start and end must differ, got {start} and {end}")
        diagonal = math.hypot(self.dx, self.dy)
        width = diagonal if crest_width is None else max(float(crest_width), diagonal)
        s = np.linspace(0.0, length, max(int(np.ceil(length / (0.5 * min(self.dx, self.dy)))), 1) + 1)
        ground = self.sample(ax + (bx - ax) * s / length, ay + (by - ay) * s / length)["elevation"]
        gx, gy = np.meshgrid(self.x, self.y)
        # The segment's geometry in plain numpy (the core has no GIS dependency); hazard.inputs.dams takes the same two
        # distances from shapely for any polyline. Clamping the projection to the ends gives the half cones.
        along = np.clip(((gx - ax) * (bx - ax) + (gy - ay) * (by - ay)) / length, 0.0, length)
        distance = np.hypot(gx - ax - (bx - ax) * along / length, gy - ay - (by - ay) * along / length)
        z = self.elevation
        if self.nodata_mask is not None:
            z = np.where(self.nodata_mask, np.nan, z)
        lift = dam_raise(z, distance, along, s, ground + height, crest_width=width, slope_deg=slope_deg)
        return replace(self, elevation=self.elevation + lift)


def dam_raise(ground, distance, along, crest_s, crest_z, *, crest_width: float, slope_deg: float) -> np.ndarray:
    """The height (m, >= 0) by which a dam or wall line raises the bed at grid points: the bed becomes

        ``max(ground, crest(s) - max(d - w/2, 0) tan β)``

    with ``ground`` the elevation there (m; where it is not finite, nodata, nothing is raised), ``distance`` ``d``
    the plan distance to the line (m), ``along`` ``s`` the distance along the line of its nearest point (m),
    ``crest(s)`` the crest elevation (m) interpolated linearly in ``crest_z`` over ``crest_s`` (m, ascending),
    ``w`` = ``crest_width`` (m) and ``β`` = ``slope_deg`` the flanks' slope (docs/model.md §9). Arrays broadcast
    together. The one formula of both ``Terrain.with_wall`` and ``hazard.inputs.dams``."""
    tan = math.tan(math.radians(slope_deg))
    bed = np.interp(along, crest_s, crest_z) - np.maximum(np.asarray(distance) - 0.5 * crest_width, 0.0) * tan
    ground = np.asarray(ground, dtype=np.float64)
    finite = np.isfinite(ground)
    return np.where(finite, np.maximum(bed - np.where(finite, ground, 0.0), 0.0), 0.0)


def _derivative(z: np.ndarray, h: float, *, axis: int, periodic: bool) -> np.ndarray:
    if periodic:
        return (np.roll(z, -1, axis=axis) - np.roll(z, 1, axis=axis)) / (2.0 * h)
    return np.gradient(z, h, axis=axis, edge_order=2 if z.shape[axis] >= 3 else 1)


def _fill_nodata(z: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Fill nodata cells with the mean of their valid neighbours, repeatedly, so derivatives near holes stay tame.

    The filled values are never used as terrain (nodes over nodata leave the run); they only keep the central
    differences of the cells next to a hole finite.
    """
    z = np.where(mask, np.nan, z).astype(np.float64)
    for _ in range(64):
        holes = np.isnan(z)
        if not holes.any():
            break
        padded = np.pad(z, 1, mode="edge")
        stack = np.stack([padded[:-2, 1:-1], padded[2:, 1:-1], padded[1:-1, :-2], padded[1:-1, 2:]])
        count = np.sum(~np.isnan(stack), axis=0)
        total = np.nansum(stack, axis=0)
        fill = np.where(count > 0, total / np.maximum(count, 1), np.nan)
        z = np.where(holes, fill, z)
    return np.where(np.isnan(z), np.nanmean(z), z)


@kernel
def locate(x, y, x0, y0, dx, dy, nx, ny, periodic_x, periodic_y):
    """Return ``(i, j, fx, fy, inside)``: the lower-left grid index, the bilinear weights, and whether the point
    lies on the cell-centred extent. Periodic directions wrap, so their indices are taken modulo the size."""
    gx = (x - x0) / dx
    gy = (y - y0) / dy
    inside = True
    if not (np.isfinite(gx) and np.isfinite(gy)):
        return 0, 0, 0.0, 0.0, False
    if periodic_x:
        gx = gx - nx * np.floor(gx / nx)
        if gx >= nx:  # a hair below zero wraps to exactly nx in floating point
            gx = 0.0
    elif gx < -0.5 or gx > nx - 0.5:
        inside = False
    if periodic_y:
        gy = gy - ny * np.floor(gy / ny)
        if gy >= ny:
            gy = 0.0
    elif gy < -0.5 or gy > ny - 0.5:
        inside = False
    if not periodic_x:
        gx = min(max(gx, 0.0), nx - 1.0)
    if not periodic_y:
        gy = min(max(gy, 0.0), ny - 1.0)
    i = int(np.floor(gx))
    j = int(np.floor(gy))
    fx = gx - i
    fy = gy - j
    if not periodic_x and i >= nx - 1:
        i = nx - 2
        fx = 1.0
    if not periodic_y and j >= ny - 1:
        j = ny - 2
        fy = 1.0
    return i, j, fx, fy, inside


@kernel
def nearest_cell(x, y, x0, y0, dx, dy, nx, ny, periodic_x, periodic_y):
    """Return ``(i, j, inside)``: the grid point (cell centre) nearest to the plan point, for per-cell rasters
    such as screen labels and erodible depth."""
    i, j, fx, fy, inside = locate(x, y, x0, y0, dx, dy, nx, ny, periodic_x, periodic_y)
    if fx >= 0.5:
        i += 1
    if fy >= 0.5:
        j += 1
    if i >= nx:
        i -= nx
    if j >= ny:
        j -= ny
    return i, j, inside


@inline_kernel
def _hermite(t, h):
    """The cubic Hermite basis on ``t`` in [0, 1] over a cell ``h`` (m) long, with its first and second
    derivatives along the plan (per m, per m²): ``(a0, a1, c0, c1, a0', a1', c0', c1', a0'', a1'', c0'', c1'')``
    for ``p = a0 p0 + a1 p1 + c0 p0' + c1 p1'`` (values ``p0, p1`` and slopes ``p0', p1'`` at the cell's ends)."""
    t2 = t * t
    t3 = t2 * t
    return (2.0 * t3 - 3.0 * t2 + 1.0, -2.0 * t3 + 3.0 * t2, h * (t3 - 2.0 * t2 + t), h * (t3 - t2),
            (6.0 * t2 - 6.0 * t) / h, (6.0 * t - 6.0 * t2) / h, 3.0 * t2 - 4.0 * t + 1.0, 3.0 * t2 - 2.0 * t,
            (12.0 * t - 6.0) / (h * h), (6.0 - 12.0 * t) / (h * h), (6.0 * t - 4.0) / h, (6.0 * t - 2.0) / h)


@inline_kernel
def sample_point(grids, x0, y0, dx, dy, periodic_x, periodic_y, slope_x, slope_y, cubic, x, y, out):
    """The bed surface at one plan point into ``out`` (7 values: ``Z, Zx, Zy, Zxx, Zxy, Zyy, valid``; see
    ``surface_grids``), docs/model.md §1.

    The surface is the bicubic Hermite patch of the cell: at its four corners it takes the grid's elevation, its
    central-difference slopes and cross derivative ``Zxy`` (``fill_grids``), and its slope and Hessian are that
    patch's own derivatives, so the gravity a node feels is the gradient of the elevation it has (C¹ across cell
    edges; the Hessian may jump there). In the interior this is the tensor Catmull-Rom (Keys) cubic; at a
    non-periodic edge the one-sided second-order slopes stand in, and the half cell beyond the last grid point
    continues the edge cell's patch. ``slope_x, slope_y`` is the terrain's background gradient: the patch is
    built on the periodic part and the plane added to the slope only (``Terrain.background_slope``).

    ``cubic`` False: every grid interpolated bilinearly instead (the slopes and curvatures of the central
    differences, not those of the sampled elevation; the point clamped onto the grid in the edge half cells).

    A point outside the extent, or in a cell with a nodata corner, gets ``valid = 0``.
    """
    ny = grids.shape[0]
    nx = grids.shape[1]
    nq = grids.shape[2]
    i, j, fx, fy, inside = locate(x, y, x0, y0, dx, dy, nx, ny, periodic_x, periodic_y)
    i1 = i + 1
    j1 = j + 1
    if i1 >= nx:
        i1 -= nx
    if j1 >= ny:
        j1 -= ny
    if not cubic:
        _bilinear(grids, i, j, i1, j1, fx, fy, inside, out)
        return
    # the patch's own coordinates, unclamped in the half cell past a non-periodic edge
    u = fx
    v = fy
    if not periodic_x:
        u = (x - x0) / dx - i
        u = min(max(u, -0.5), 1.5)
    if not periodic_y:
        v = (y - y0) / dy - j
        v = min(max(v, -0.5), 1.5)
    if not (math.isfinite(u) and math.isfinite(v)):
        u = fx
        v = fy
    (xa0, xa1, xc0, xc1, xa0d, xa1d, xc0d, xc1d, xa0dd, xa1dd, xc0dd, xc1dd) = _hermite(u, dx)
    (ya0, ya1, yc0, yc1, ya0d, ya1d, yc0d, yc1d, ya0dd, ya1dd, yc0dd, yc1dd) = _hermite(v, dy)
    z = 0.0
    zx = 0.0
    zy = 0.0
    zxx = 0.0
    zxy = 0.0
    zyy = 0.0
    for corner in range(4):
        if corner == 0:
            ci, cj, xa, xad, xadd, xc, xcd, xcdd = i, j, xa0, xa0d, xa0dd, xc0, xc0d, xc0dd
            ya, yad, yadd, yc, ycd, ycdd = ya0, ya0d, ya0dd, yc0, yc0d, yc0dd
        elif corner == 1:
            ci, cj, xa, xad, xadd, xc, xcd, xcdd = i1, j, xa1, xa1d, xa1dd, xc1, xc1d, xc1dd
            ya, yad, yadd, yc, ycd, ycdd = ya0, ya0d, ya0dd, yc0, yc0d, yc0dd
        elif corner == 2:
            ci, cj, xa, xad, xadd, xc, xcd, xcdd = i, j1, xa0, xa0d, xa0dd, xc0, xc0d, xc0dd
            ya, yad, yadd, yc, ycd, ycdd = ya1, ya1d, ya1dd, yc1, yc1d, yc1dd
        else:
            ci, cj, xa, xad, xadd, xc, xcd, xcdd = i1, j1, xa1, xa1d, xa1dd, xc1, xc1d, xc1dd
            ya, yad, yadd, yc, ycd, ycdd = ya1, ya1d, ya1dd, yc1, yc1d, yc1dd
        f = grids[cj, ci, 0]
        fx_ = grids[cj, ci, 1] - slope_x
        fy_ = grids[cj, ci, 2] - slope_y
        fxy = grids[cj, ci, 4]
        # the corner's part along y (value, slope, curvature), for the value and for the x-slope data
        p0 = ya * f + yc * fy_
        p1 = yad * f + ycd * fy_
        p2 = yadd * f + ycdd * fy_
        q0 = ya * fx_ + yc * fxy
        q1 = yad * fx_ + ycd * fxy
        q2 = yadd * fx_ + ycdd * fxy
        z += xa * p0 + xc * q0
        zx += xad * p0 + xcd * q0
        zxx += xadd * p0 + xcdd * q0
        zy += xa * p1 + xc * q1
        zxy += xad * p1 + xcd * q1
        zyy += xa * p2 + xc * q2
    out[0] = z
    out[1] = zx + slope_x
    out[2] = zy + slope_y
    out[3] = zxx
    out[4] = zxy
    out[5] = zyy
    out[nq - 1] = _valid(grids, i, j, i1, j1, fx, fy, inside)


@inline_kernel
def _valid(grids, i, j, i1, j1, fx, fy, inside):
    """1.0 if the point is on the extent and every grid point its bilinear weights use has data, else 0.0."""
    nq = grids.shape[2]
    w00 = (1.0 - fx) * (1.0 - fy)
    w10 = fx * (1.0 - fy)
    w01 = (1.0 - fx) * fy
    w11 = fx * fy
    valid = inside
    if valid:
        if ((w00 > 0.0 and grids[j, i, nq - 1] < 0.5) or (w10 > 0.0 and grids[j, i1, nq - 1] < 0.5)
                or (w01 > 0.0 and grids[j1, i, nq - 1] < 0.5) or (w11 > 0.0 and grids[j1, i1, nq - 1] < 0.5)):
            valid = False
    return 1.0 if valid else 0.0


@inline_kernel
def _bilinear(grids, i, j, i1, j1, fx, fy, inside, out):
    """Every grid interpolated bilinearly from the cell's four corners into ``out`` (``sample_point``,
    ``cubic`` False)."""
    nq = grids.shape[2]
    w00 = (1.0 - fx) * (1.0 - fy)
    w10 = fx * (1.0 - fy)
    w01 = (1.0 - fx) * fy
    w11 = fx * fy
    for q in range(nq - 1):
        out[q] = (w00 * grids[j, i, q] + w10 * grids[j, i1, q]
                  + w01 * grids[j1, i, q] + w11 * grids[j1, i1, q])
    out[nq - 1] = _valid(grids, i, j, i1, j1, fx, fy, inside)


@kernel
def sample_surface(grids, x0, y0, dx, dy, periodic_x, periodic_y, slope_x, slope_y, cubic, xs, ys, out):
    """``sample_point`` for arrays of points; ``out`` has shape (n, 7)."""
    for k in range(xs.shape[0]):
        sample_point(grids, x0, y0, dx, dy, periodic_x, periodic_y, slope_x, slope_y, cubic, xs[k], ys[k], out[k])


@kernel
def place_node(nodes, i, x, y, bed, sample):
    """Node row ``i`` to plan ``(x, y)`` with the terrain sampled there (``bed`` a ``records.Bed``, ``sample`` a
    scratch of 7): position, elevation, slopes and curvatures. Returns False, and writes nothing, off the terrain
    (outside it or on a nodata cell)."""
    sample_point(bed.grids, bed.x0, bed.y0, bed.dx, bed.dy, bed.periodic_x, bed.periodic_y, bed.slope_x,
                 bed.slope_y, bed.cubic, x, y, sample)
    if sample[6] < 0.5:
        return False
    nodes[i, X] = x
    nodes[i, Y] = y
    nodes[i, Z] = sample[0]
    nodes[i, ZX] = sample[1]
    nodes[i, ZY] = sample[2]
    nodes[i, ZXX] = sample[3]
    nodes[i, ZXY] = sample[4]
    nodes[i, ZYY] = sample[5]
    return True


@kernel
def _patch_curvature(grids, x0, y0, dx, dy, periodic_x, periodic_y, slope_x, slope_y, out):
    """The largest Frobenius norm of the bed's Hessian (1/m) over each cell's patch, sampled at its corners,
    edge midpoints and centre, into ``out`` (ny, nx): ``out[j, i]`` for the patch from grid point ``(i, j)`` to
    ``(i + 1, j + 1)`` (the last row and column: the wrapping patch of a periodic direction, else a copy)."""
    ny = grids.shape[0]
    nx = grids.shape[1]
    s = np.empty(7)
    for j in range(ny):
        for i in range(nx):
            pi = i if (periodic_x or i < nx - 1) else nx - 2
            pj = j if (periodic_y or j < ny - 1) else ny - 2
            k = 0.0
            for a in range(3):
                for b in range(3):
                    sample_point(grids, x0, y0, dx, dy, periodic_x, periodic_y, slope_x, slope_y, True,
                                 x0 + (pi + 0.5 * a) * dx, y0 + (pj + 0.5 * b) * dy, s)
                    k = max(k, math.sqrt(s[3] * s[3] + 2.0 * s[4] * s[4] + s[5] * s[5]))
            out[j, i] = k


@kernel
def _dilate(a, periodic_x, periodic_y, out):
    """``out[j, i]``: the largest of ``a`` over the 3 x 3 cells round ``(i, j)`` (wrapping periodic
    directions, clipped at the others)."""
    ny = a.shape[0]
    nx = a.shape[1]
    for j in range(ny):
        for i in range(nx):
            m = a[j, i]
            for dj in range(-1, 2):
                jj = j + dj
                if periodic_y:
                    jj = (jj + ny) % ny
                elif jj < 0 or jj >= ny:
                    continue
                for di in range(-1, 2):
                    ii = i + di
                    if periodic_x:
                        ii = (ii + nx) % nx
                    elif ii < 0 or ii >= nx:
                        continue
                    m = max(m, a[jj, ii])
            out[j, i] = m


def crossing_reach(grids, x0, y0, dx, dy, periodic_x, periodic_y, slope_x, slope_y, turn: float,
                   far: float) -> np.ndarray:
    """How far (m) a node in each cell may move across the plan in one step so that the bed's slope changes by
    at most ``turn`` along the way (docs/model.md §8.5): ``max over k of min(k Δ, turn / K_k)``, ``Δ`` the
    smaller cell side and ``K_k`` the largest Hessian norm (1/m, :func:`_patch_curvature`) over the cells within
    ``k`` cells — every cell a move of ``k Δ`` can reach or cross —, for ``k Δ`` up to ``far`` (m, the farthest
    the other limits of the step allow); ``(ny, nx)``, indexed as ``_patch_curvature``. A plane gets ``far``."""
    ny, nx = grids.shape[:2]
    cell = min(dx, dy)
    kmax = max(1, int(math.ceil(far / cell)))
    curv = np.empty((ny, nx))
    _patch_curvature(grids, x0, y0, dx, dy, periodic_x, periodic_y, slope_x, slope_y, curv)
    reach = np.zeros((ny, nx))
    dilated = np.empty((ny, nx))
    for k in range(1, kmax + 1):
        _dilate(curv, periodic_x, periodic_y, dilated)
        curv, dilated = dilated, curv
        with np.errstate(divide="ignore"):
            allowed = np.minimum(k * cell, turn / curv)
        np.maximum(reach, allowed, out=reach)
        if np.all(turn / np.maximum(curv, 1e-300) < k * cell):
            break  # no cell can reach farther
    return np.minimum(reach, kmax * cell)
