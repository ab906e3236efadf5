"""SPH interpolation on the plan: the kernel, heights by summation, the pressure gradient (docs/model.md §8).

Node ``I`` carries a fictitious volume ``mI`` (m³). Summed over the plan, ``Σ_J mJ W_IJ`` is the volume per unit
plan area, i.e. the *vertical* thickness ``hv``; the bed-normal height is ``h = hv cos θ`` (θ the local bed
slope). Working with plan density keeps volume conservation exact (``Σ mI`` is the volume) on any slope.

- Cubic-spline kernel, ``W(r, ℓ) = σ w(r/ℓ)``, ``σ = 10 / (7 π ℓ²)``, support ``2ℓ``; pairs use the mean
  smoothing length ``ℓ_IJ = (ℓI + ℓJ)/2`` so ``W_IJ = W_JI`` and ``∇I W_IJ = -∇J W_JI``.
- Heights by summation (thesis 2.66): ``hv_I = Σ_J mJ W_IJ``, or normalised near edges (thesis 2.67,
  ``Numerics.normalise_heights``): ``Σ mJ WIJ / Σ (mJ/hJ) WIJ``. Evaluated with the previous step's ``hJ``,
  that form has every uniform field as a fixed point whatever the node spacing (a spreading layer would never
  thin), so ``mJ/hJ`` — the node's plan area — is taken instead from the number density, ``1 / Σ_K W_JK``.
  The normalised sum (the default) keeps the full height up to the last node; the plain sum tapers to zero
  over one support at a free edge.
- Pressure gradient, symmetric (thesis 2.72–2.73): ``-(1/hv_I) ∇P_I ≈ -Σ_J mJ (P_I/hv_I² + P_J/hv_J²) ∇I W_IJ``,
  where ``P = ½ g cos²θ hv²`` (so that ``(1/hv) ∇P = g cos θ ∇h`` on a plane: the bed-normal hydrostatic
  pressure of Savage–Hutter, docs/model.md §1). Each pair's contributions are equal and opposite: momentum is
  conserved pairwise.

The loops run over the evaluation's neighbour list (``neighbours.neighbour_list``: per node its own set
``nbr[i, :nown[i]]`` and the other set from the row's end), in parallel over nodes; each node writes only its own
row. The list holds a few candidates beyond a pair's support ``r < 2 ℓ_IJ``; the pair loops take them along with a
kernel that is zero there (:func:`w_pair`, :func:`dw_pair`: no branches) and are compiled with a fastmath subset
(``_jit.pair_kernel``), so that they vectorise. That sums in another order than a scalar loop: results move at
rounding level (``debrisflow verify --quick``: errors by at most 3e-12 relative, most below 3e-13; quantities that
are themselves rounding noise, such as the 2P-vs-1P difference of locked phases, by ~1e-16 absolute), the NaN/inf
checks are unaffected. The vector lanes follow the list, so a candidate beyond the support moves a sum at rounding
level although it adds zero: the list's content (its support, its order) is part of what a run computes.
"""

from __future__ import annotations

import math

from ._jit import bits_float, float_bits, kernel, pair_function, pair_kernel, parallel_kernel, prange
from .fields import NODE_COLUMNS
from .neighbours import wrap

SIGMA2D = 10.0 / (7.0 * math.pi)
SIGMA1D = 2.0 / 3.0

# Node row layout: one row per node, the columns of ``fields.NODE_COLUMNS`` (docs/fields.md) in the table's order
# (tests/debrisflow/test_fields.py checks each name against the table).
(X, Y, VX, VY, VOL, HV, H, ELL, PRES, DPB, X0, Y0, Z, SPEED, ZX, ZY, ZXX, ZXY, ZYY, AX, AY, ALIVE, ID,
 PHASE, HS, HW, POR, SAT, DPM, OVX, OVY, QB, RH) = NODE_COLUMNS.indices()
NCOL = len(NODE_COLUMNS)
# The pair passes read a neighbour's fields from a compact copy ``pf`` (at most ``NPF`` float64 a row, gathered
# by :func:`gather_fields` or written by the pass before) instead of from the node table, which is one array per
# field (column-major, ``build.build_run``): a neighbour then costs one or two cache lines, not one a field
# (measured against the 264-byte rows the table once had: the height passes 0.8x, the pressure pass 0.9x). The
# first four columns are the same in every layout.
HEIGHT_FIELDS = (X, Y, ELL, VOL, DPM, DPB, QB)  # sum_heights; sum_other_phase mode 0 (the other set's DPM, DPB, QB)
PRESSURE_FIELDS = (X, Y, ELL, VOL, HV, H, PRES, VX, VY, POR)  # pressure_acceleration
VELOCITY_FIELDS = (X, Y, ELL, VOL, VX, VY, VX)  # sum_other_phase mode 1 (the velocities)
NPF = 10
SOLID, FLUID = 0.0, 1.0
"""``PHASE`` values: the one-phase mixture's nodes are ``SOLID`` rows (they carry the columns)."""


@kernel
def w_cubic(r, ell, dim):
    """Cubic-spline kernel value (1/m² on the plan; 1/m for ``dim = 1``, a flume along x)."""
    q = r / ell
    s = SIGMA2D / (ell * ell) if dim == 2 else SIGMA1D / ell
    if q < 1.0:
        return s * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    if q < 2.0:
        t = 2.0 - q
        return s * 0.25 * t * t * t
    return 0.0


@kernel
def dw_cubic(r, ell, dim):
    """Radial derivative dW/dr of the cubic spline (1/m³, 1/m² in 1-D); times ``r_vec / r`` for the gradient."""
    q = r / ell
    s = SIGMA2D / (ell * ell * ell) if dim == 2 else SIGMA1D / (ell * ell)
    if q < 1.0:
        return s * (-3.0 * q + 2.25 * q * q)
    if q < 2.0:
        t = 2.0 - q
        return -s * 0.75 * t * t
    return 0.0


@pair_function
def w_pair(r2, ell, dim):
    """:func:`w_cubic` at the squared distance ``r2``, without branches (``W ∝ ¼ (2-q)₊³ - (1-q)₊³``, 0 beyond the
    support ``q = 2``), for the vectorised pair loops."""
    q = math.sqrt(r2) / ell
    s = SIGMA2D / (ell * ell) if dim == 2 else SIGMA1D / ell
    a = max(2.0 - q, 0.0)
    b = max(1.0 - q, 0.0)
    return s * (0.25 * a * a * a - b * b * b)


@pair_function
def dw_pair(r, ell, dim):
    """:func:`dw_cubic` without branches (``dW/dq ∝ 3 (1-q)₊² - ¾ (2-q)₊²``), 0 beyond the support."""
    q = r / ell
    s = SIGMA2D / (ell * ell * ell) if dim == 2 else SIGMA1D / (ell * ell)
    a = max(2.0 - q, 0.0)
    b = max(1.0 - q, 0.0)
    return s * (3.0 * b * b - 0.75 * a * a)


@parallel_kernel
def gather_fields(nodes, n, cols, pf):
    """``pf[i, q] = nodes[i, cols[q]]`` for the rows ``i < n``: the compact copy the pair passes read
    (``HEIGHT_FIELDS``, ``PRESSURE_FIELDS`` or ``VELOCITY_FIELDS``)."""
    for i in prange(n):
        copy_fields(nodes, i, cols, pf)


@kernel
def copy_fields(nodes, i, cols, pf):
    """Row ``i`` of :func:`gather_fields`, for a per-node pass that has just written the row (and so saves the
    gather its own sweep over the node rows)."""
    for q in range(len(cols)):
        pf[i, q] = nodes[i, cols[q]]


@pair_function
def pair(pf, xi, yi, li, j, period_x, period_y, periodic_x, periodic_y):
    """A pair's plan separation ``(rx, ry)`` (m, minimum image), its square and the mean smoothing length
    ``ℓ_IJ`` (m), node ``I`` at ``(xi, yi)`` with ``ℓI = li``, node ``J`` the row ``j`` of the compact copy ``pf``
    (:func:`gather_fields`); the pair is in support when ``r² < 4 ℓ_IJ²``."""
    rx = wrap(xi - pf[j, 0], period_x, periodic_x)
    ry = wrap(yi - pf[j, 1], period_y, periodic_y)
    return rx, ry, rx * rx + ry * ry, 0.5 * (li + pf[j, 2])


@pair_kernel
def sum_heights(nodes, pf, n, nbr, nown, dom, mode, density, out):
    """Kernel sums over the neighbours *of the node's own phase* (two-phase runs keep two node sets in one
    array, docs/model.md §8; a one-phase run has one), by ``mode``:

    - 0: ``out[I] = hv_I = Σ_J mJ W_IJ``, volume per plan area (m) by summation (thesis 2.66);
    - 1: ``out[I] = ν_I = Σ_J W_IJ``, the node number density (1/m²), whose inverse is the node's plan area;
    - 2: ``out[I] = Σ_J mJ W_IJ / Σ_J W_IJ / ν_J``, the summation normalised near edges (thesis 2.67) with
      ``mJ / hJ`` taken as the node's plan area ``1/ν_J`` from ``density`` (a mode-1 pass).

    ``dom`` the plan (``records.Domain``); ``pf`` the neighbours' fields (``HEIGHT_FIELDS``).
    """
    periodic_x = dom.periodic_x
    periodic_y = dom.periodic_y
    period_x = dom.period_x
    period_y = dom.period_y
    dim = dom.dim
    for i in prange(n):
        if nodes[i, ALIVE] == 0.0:
            out[i] = 0.0
            continue
        xi = nodes[i, X]
        yi = nodes[i, Y]
        li = nodes[i, ELL]
        num = 0.0
        den = 0.0
        for k in range(nown[i]):
            j = nbr[i, k]
            rx, ry, r2, ell = pair(pf, xi, yi, li, j, period_x, period_y, periodic_x, periodic_y)
            w = w_pair(r2, ell, dim)  # 0 for the list's candidates beyond the support
            if mode == 1:
                num += w
            else:
                num += pf[j, 3] * w
                if mode == 2:
                    den += w / density[j]
        out[i] = num / den if (mode == 2 and den > 0.0) else num


@pair_kernel
def pressure_acceleration(nodes, pf, n, nbr, nown, dom, g, alpha, porosity_terms, rho_s, rho_w, density,
                          approach):
    """Plan acceleration (m/s²) from the depth-integrated pressure into ``nodes[:, AX:AY+1]``:
    ``-Σ_J mJ (P_I/hv_I² + P_J/hv_J² + Π_IJ) ∇I W_IJ``; and into ``approach[I]`` the fastest approach speed of
    a neighbour, ``max_J max(0, -v_IJ · r_IJ / |r_IJ|) ℓ_I / ℓ_IJ`` (m/s): with ``sqrt(g h)`` the node's signal
    speed (Monaghan's; the time step's limit, ``stepper.stable_step``), each pair's over its own length ``ℓ_IJ``
    (for pairs of like ℓ, ``ℓ_I / ℓ_IJ ≈ 1``; a wide neighbour's pair sets the step by its own, longer scale).

    ``Π_IJ`` is Monaghan's artificial viscosity for approaching pairs, written for shallow water:
    ``Π_IJ = -α c̄ μ_IJ / h̄``, ``μ_IJ = ℓ (v_IJ · r_IJ) / (r² + 0.01 ℓ²)`` (0 for receding pairs),
    ``c = sqrt(g h)``. Without it the sharp corners of a release ring on without damping and, at fine
    resolution, grow into node clumping; ``α`` of 0.05–0.1 removes that at an error cost the Ritter case shows.
    It is symmetric in I and J, so momentum stays conserved.

    Two-phase runs (docs/model.md §3): each phase feels the gradient of its own pressure ``Πα`` (in ``PRES``) over its
    own node set (``HV`` its own vertical phase height), and with ``porosity_terms`` the porosity-gradient terms of
    the full form (thesis eqs. 2.38–2.41): ``-(Fs/hs) ∇n`` on the solid, ``+(Fw/hw) ∇n`` on the fluid, with
    ``Fs = ½ (ρw/ρs) g h² + h Δp̄/ρs`` and ``Fw = ½ g h² + h Δp̄/ρw`` (h the bed-normal mixture height, Δp̄ in
    ``DPM``); they cancel in the mixture sum. ``∇n_I = Σ_J (n_J - n_I) ∇I W_IJ / ν_J`` over the node's own set,
    ``ν`` the set's number density (``density``), which vanishes for a uniform porosity. ``dom`` the plan
    (``records.Domain``), ``pf`` the neighbours' fields (``PRESSURE_FIELDS``)."""
    periodic_x = dom.periodic_x
    periodic_y = dom.periodic_y
    period_x = dom.period_x
    period_y = dom.period_y
    dim = dom.dim
    for i in prange(n):
        if nodes[i, ALIVE] == 0.0:
            nodes[i, AX] = 0.0
            nodes[i, AY] = 0.0
            approach[i] = 0.0
            continue
        xi = nodes[i, X]
        yi = nodes[i, Y]
        li = nodes[i, ELL]
        pi_ = nodes[i, PRES] / (nodes[i, HV] * nodes[i, HV])
        vxi = nodes[i, VX]
        vyi = nodes[i, VY]
        ci = math.sqrt(g * nodes[i, H])
        ax = 0.0
        ay = 0.0
        gnx = 0.0
        gny = 0.0
        fastest = 0  # the bits of 0.0
        phase = nodes[i, PHASE]
        ni = nodes[i, POR]
        hvi = nodes[i, HV]
        for k in range(nown[i]):
            j = nbr[i, k]
            rx, ry, r2, ell = pair(pf, xi, yi, li, j, period_x, period_y, periodic_x, periodic_y)
            # the node itself (r = 0) and the candidates beyond the support contribute nothing; the pair terms
            # are computed for every candidate and masked, so that the loop has no branches
            inside = r2 > 0.0 and r2 < 4.0 * ell * ell
            r = math.sqrt(r2)
            hj = pf[j, 4]
            vr = (vxi - pf[j, 7]) * rx + (vyi - pf[j, 8]) * ry
            closing = min(vr, 0.0)
            mu = ell * closing / (r2 + 0.01 * ell * ell)
            cbar = 0.5 * (ci + math.sqrt(g * pf[j, 5]))
            visc = -alpha * cbar * mu / (0.5 * (hvi + hj))
            dw = dw_pair(r, ell, dim) / r
            f = pf[j, 3] * (pi_ + pf[j, 6] / (hj * hj) + visc) * dw if inside else 0.0
            ax -= f * rx
            ay -= f * ry
            # a maximum of non-negative floats taken on their bits (``_jit.float_bits``): exact, and it vectorises;
            # the pair's closing speed counts over the pair's own length ℓ_IJ (scaled to ℓ_I), so a wide
            # neighbour closing in over its long support does not set the step of a node with a short one
            fastest = max(fastest, float_bits(max(-closing / r, 0.0) * (li / ell) if inside else 0.0))
            # summed whether or not it is used: a branch here would keep the loop from vectorising
            fn = (pf[j, 9] - ni) * dw / density[j] if inside else 0.0
            gnx += fn * rx
            gny += fn * ry
        if porosity_terms:
            h = nodes[i, H]
            if phase == SOLID:
                c = -(0.5 * (rho_w / rho_s) * g * h * h + h * nodes[i, DPM] / rho_s) / nodes[i, HV]
            else:
                c = (0.5 * g * h * h + h * nodes[i, DPM] / rho_w) / nodes[i, HV]
            ax += c * gnx
            ay += c * gny
        nodes[i, AX] = ax
        nodes[i, AY] = ay
        approach[i] = bits_float(fastest)


@pair_function
def set_sums(nodes, pf, i, nbr, lo, hi, dom, density):
    """Sums over ``nbr[i, lo:hi]`` for :func:`sum_other_phase`: ``(Σ wn, Σ mJ WIJ, Σ wn fJ)`` for the columns
    4, 5, 6 of the neighbours' fields ``pf`` (``f``; ``HEIGHT_FIELDS``: DPM, DPB, QB; ``VELOCITY_FIELDS``: VX, VY,
    VX), with ``wn = WIJ / ν_J`` (``density`` given) or ``mJ WIJ`` (``density`` of length 0)."""
    periodic_x = dom.periodic_x
    periodic_y = dom.periodic_y
    period_x = dom.period_x
    period_y = dom.period_y
    dim = dom.dim
    xi = nodes[i, X]
    yi = nodes[i, Y]
    li = nodes[i, ELL]
    by_density = density.shape[0] > 0
    d = 0.0
    v = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    for k in range(lo, hi):
        j = nbr[i, k]
        rx, ry, r2, ell = pair(pf, xi, yi, li, j, period_x, period_y, periodic_x, periodic_y)
        w = w_pair(r2, ell, dim)
        mw = pf[j, 3] * w
        wn = w / density[j] if by_density else mw
        d += wn
        v += mw
        s1 += pf[j, 4] * wn
        s2 += pf[j, 5] * wn
        s3 += pf[j, 6] * wn
    return d, v, s1, s2, s3


@pair_kernel
def sum_other_phase(nodes, pf, n, nbr, nown, noth, dom, mode, normalise, density, out, own_out):
    """What a node of one phase sees of the other phase's node set (docs/model.md §8: heights interpolated across
    the sets). Shepard weights ``W_IJ / ν_J`` over the other set, ``ν`` its number density (``density``); ``pf``
    the neighbours' fields (:func:`gather_fields`: ``HEIGHT_FIELDS`` for mode 0, ``VELOCITY_FIELDS`` for mode 1):

    - ``mode`` 0: ``out[I] = (h_other, Δp̄, Δpb, q)``: the other phase's vertical height (m; normalised as
      :func:`sum_heights` mode 2, or the plain sum ``Σ mJ WIJ`` without ``normalise``) and, seen from a fluid
      node, the solid columns' depth-mean and basal excess pressures (Pa) and basal Darcy flux (m/s) — zeros where
      no node of the other set is in reach; and, in the same pass, ``own_out[I]`` the node's own-phase height
      exactly as :func:`sum_heights` gives it (mode 2 with ``normalise``, else mode 0) — one neighbour pass for
      both sets;
    - ``mode`` 1: ``OVX, OVY`` of the node := the relative velocity ``w = ṽs - ṽw`` at the node, both phases'
      plan velocities interpolated there with the same weights (``Σ mJ vJ WIJ / Σ mJ WIJ`` over each set;
      ``density`` unused); 0 where either set is out of reach. Interpolating *both* keeps the kernel's smoothing
      out of ``w``: two sets moving as one have ``w = 0`` exactly, however steep the velocity field.
    """
    width = nbr.shape[1]
    for i in prange(n):
        if nodes[i, ALIVE] == 0.0:
            if mode == 0:
                for q in range(4):
                    out[i, q] = 0.0
            continue
        phase = nodes[i, PHASE]
        lo = width - noth[i]
        if mode == 0:
            own_den, g1, _, _, _ = set_sums(nodes, pf, i, nbr, 0, nown[i], dom, density)
            den, num, f1, f2, f3 = set_sums(nodes, pf, i, nbr, lo, width, dom, density)
        else:
            own_den, _, g1, g2, _ = set_sums(nodes, pf, i, nbr, 0, nown[i], dom, density[:0])
            den, _, f1, f2, _ = set_sums(nodes, pf, i, nbr, lo, width, dom, density[:0])
        if mode == 0:
            own_out[i] = g1 / own_den if (normalise and own_den > 0.0) else g1
            if den > 0.0:
                out[i, 0] = num / den if normalise else num
                out[i, 1] = f1 / den
                out[i, 2] = f2 / den
                out[i, 3] = f3 / den
            else:
                for q in range(4):
                    out[i, q] = 0.0
        else:
            if den > 0.0 and own_den > 0.0:
                sign = 1.0 if phase == SOLID else -1.0
                nodes[i, OVX] = sign * (g1 / own_den - f1 / den)
                nodes[i, OVY] = sign * (g2 / own_den - f2 / den)
            else:
                nodes[i, OVX] = 0.0
                nodes[i, OVY] = 0.0
