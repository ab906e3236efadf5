"""The state layer's declaration: every node-row column, counter, status code, map layer and two-phase parameter.

One table per kind of state, each entry with its name as the kernels use it, its index, dtypes, unit and meaning.
The kernels' integer constants are unpacked from these tables (``sph.py``: ``X, Y, ... = NODE_COLUMNS.indices()``),
so numba still sees plain ``int`` globals; the snapshot variables and the observer's node dict take their names and
units from :data:`NODE_COLUMNS`; ``docs/fields.md`` is generated from all tables by :func:`markdown` (``python -m
debrisflow.cli fields > docs/fields.md``) and ``tests/debrisflow/test_fields.py`` checks the committed copy against it.

Numba compiles these values into the kernels as constants, and its on-disk cache does not see a change to this file
(it checks only the kernel's own source file); ``debrisflow._jit.refresh_stale_cache`` drops the package's cached
kernels at import when this file or a kernel module changed, so the next run compiles with the new layout.

Inside a run the nodes are one ``(n, NCOL)`` float64 array, one row per node (two-phase runs hold the solid rows
then the fluid rows). Columns whose values are integers or flags (``ALIVE``, ``ID``, ``PHASE``, ``RH``) are stored
as float64 like the rest; :attr:`Field.dtype` says what they are, :attr:`Field.stored` how they are held.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The model levels of docs/model.md §2, and the short names :attr:`Field.levels` uses for groups of them.
LEVELS = ("1P", "1P+pwp", "2P", "2P+pwp")
LEVEL_GROUPS = {"all": LEVELS, "pwp": ("1P+pwp", "2P+pwp"), "2P": ("2P", "2P+pwp")}

#: What :attr:`Field.kind` says about a node column's lifetime.
KINDS = {
    "state": "carried from step to step and changed by the integrator: the run's state",
    "constant": "set when the rows are built and never changed",
    "derived": "recomputed from the state at every force evaluation (or kick, or drift) and kept in the row for "
               "the passes, the maps and the snapshots that read it",
    "scratch": "written and read within one pass; meaningless between passes",
}


@dataclass(frozen=True)
class Field:
    """One entry of a table.

    name : the kernels' constant (``HV``, ``C_KE``, ``MAX_HEIGHT``, ...). index : its value, the row column or
    array position. unit : UDUNITS string (``1`` for pure numbers, flags and codes). meaning : one line, also the
    CF ``long_name`` of the snapshot variable or map. dtype : what the value is (``float64``; ``int64``, ``int8`` or
    ``bool`` for indices, codes and flags). stored : the dtype of the array that holds it. levels : ``all``,
    ``pwp`` or ``2P`` (:data:`LEVEL_GROUPS`): the levels in which the value carries information; in the others it
    holds the constant given in ``note``. kind : a key of :data:`KINDS` (node columns). key : the name in the node
    dicts (observer state, :meth:`~debrisflow.SimulationResult.final_nodes`); a map layer's variable name in the
    maps ``Dataset``. snapshot : the variable name in
    ``SimulationResult.snapshots``. text : a status code's words (``SimulationResult.status``). scale : a map's
    factor from the solver's SI value to ``unit``. note : who sets it, and what else a reader needs.
    """

    name: str
    index: int
    unit: str
    meaning: str
    dtype: str = "float64"
    stored: str = "float64"
    levels: str = "all"
    kind: str = "state"
    key: str | None = None
    snapshot: str | None = None
    text: str | None = None
    scale: float = 1.0
    note: str = ""


class Table:
    """An ordered, named set of :class:`Field` entries (iterate, ``len``, ``table["HV"]``)."""

    def __init__(self, title: str, doc: str, fields: tuple[Field, ...], columns: tuple[str, ...]):
        self.title = title
        self.doc = doc
        self.fields = fields
        self.columns = columns  # the Field attributes docs/fields.md shows for this table
        self._by_name = {f.name: f for f in fields}

    def __iter__(self):
        return iter(self.fields)

    def __len__(self) -> int:
        return len(self.fields)

    def __getitem__(self, name: str) -> Field:
        return self._by_name[name]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    def indices(self) -> tuple[int, ...]:
        """The entries' indices in the table's order, for a module to unpack its constants from:
        ``A, B, C = TABLE.indices()`` (``tests/debrisflow/test_fields.py`` checks every such name against the table)."""
        return tuple(f.index for f in self.fields)

    def in_index_order(self) -> tuple[Field, ...]:
        return tuple(sorted(self.fields, key=lambda f: f.index))


def _col(name, index, unit, meaning, **kw) -> Field:
    return Field(name, index, unit, meaning, **kw)


NODE_COLUMNS = Table(
    "Node-row columns",
    "The columns of the ``(n, NCOL)`` node array (``debrisflow.sph``; column-major in a run, one contiguous array "
    "per field). A two-phase run holds a solid and a fluid "
    "row per release node, each with every column; for the one-phase levels every row is ``PHASE = SOLID``.",
    (
        _col("X", 0, "m", "plan x position", key="x", snapshot="x", note="moved by the drift"),
        _col("Y", 1, "m", "plan y position", key="y", snapshot="y", note="moved by the drift"),
        _col("VX", 2, "m s-1", "plan x velocity (plan component of the bed-tangent velocity)", key="vx",
             snapshot="velocity_x", note="set by the half kicks; scaled by erosion (momentum kept)"),
        _col("VY", 3, "m s-1", "plan y velocity (plan component of the bed-tangent velocity)", key="vy",
             snapshot="velocity_y", note="as VX"),
        _col("VOL", 4, "m3", "node volume (fictitious volume m; in 2P the phase volume)", key="volume",
             snapshot="volume", note="grows by erosion; a fluid node shrinks as it drains over a screen; in 2P "
             "the solid row holds (1-n) m and the fluid row n m (docs/model.md §8.1)"),
        _col("HV", 5, "m", "vertical thickness, volume per plan area (in 2P the own phase's vertical height)",
             kind="derived", note="the SPH sum of each evaluation, floored at 1e-9 m (docs/model.md §8.2)"),
        _col("H", 6, "m", "bed-normal flow height hv cos(theta) (in 2P the bulk height of the mixture)",
             kind="derived", key="height", snapshot="flow_height",
             note="node_state (1P) or twophase.phase_state (2P, thesis eq. 4.6: with the unsaturated layer)"),
        _col("ELL", 7, "m", "SPH smoothing length", snapshot="smoothing_length",
             note="follows the node spacing, kappa sqrt(m / hv), but grows by at most ELL_GROWTH per evaluation, "
             "so it depends on its last value; capped at Numerics.smoothing_growth times the release's median "
             "(docs/model.md §8.4)"),
        _col("PRES", 8, "m3 s-2", "depth-integrated pressure per density, 1/2 g cos^2(theta) hv^2 (in 2P Pi_s or "
             "Pi_w)", kind="derived", note="read by the pressure-gradient pass (docs/model.md §8.3)"),
        _col("DPB", 9, "Pa", "basal excess pore pressure", kind="derived", levels="pwp",
             key="basal_excess_pore_pressure", snapshot="basal_excess_pore_pressure",
             note="the base of the node's column after each step (the column itself, dp, is held outside the "
             "rows); fluid rows hold the solid set's value interpolated at them; 0 without pore pressure"),
        _col("X0", 10, "m", "plan x position at the start of the run (an inflow node's: its entry point)",
             kind="constant", key="x0", note="read by the verification (case frictional_stop: displacement of a "
             "block at rest) and by the checkpoints (where an inflow node's first segment starts)"),
        _col("Y0", 11, "m", "plan y position at the start of the run (an inflow node's: its entry point)",
             kind="constant", key="y0", note="as X0"),
        _col("Z", 12, "m", "bed elevation at the node", kind="derived",
             note="sampled from the terrain at every drift; no kernel reads it"),
        _col("SPEED", 13, "m s-1", "speed along the bed, sqrt(vx^2 + vy^2 + (grad Z . v)^2)", kind="derived",
             key="speed", snapshot="speed",
             note="set by the implicit basal law of each half kick (erosion reads the first one's, before the "
             "drift); read by the time step, the maps and the stopping criteria; 0 for a node drained away"),
        _col("ZX", 14, "1", "bed slope dZ/dx at the node", kind="derived", note="sampled at every drift"),
        _col("ZY", 15, "1", "bed slope dZ/dy at the node", kind="derived", note="sampled at every drift"),
        _col("ZXX", 16, "m-1", "bed curvature d2Z/dx2 at the node", kind="derived", note="sampled at every drift"),
        _col("ZXY", 17, "m-1", "bed curvature d2Z/dxdy at the node", kind="derived", note="sampled at every drift"),
        _col("ZYY", 18, "m-1", "bed curvature d2Z/dy2 at the node", kind="derived", note="sampled at every drift"),
        _col("AX", 19, "m s-2", "plan x acceleration from the pressure gradient", kind="derived",
             note="written by the evaluation, read by the half kick after it and the first of the next step"),
        _col("AY", 20, "m s-2", "plan y acceleration from the pressure gradient", kind="derived", note="as AX"),
        _col("ALIVE", 21, "1", "1 while the node is on the terrain, 0 once it left (or drained away)",
             dtype="bool", note="cleared by the drift off the terrain or over nodata, and by a fluid node "
             "draining whole; removed rows are dropped at the next resort"),
        _col("ID", 22, "1", "the node's index in the initial node set (2P fluid rows: N..2N-1; inflow rows after "
             "them, in entry order)", dtype="int64",
             kind="constant", key="id", note="rows are permuted into cell order; ID names the node across "
             "snapshots (the snapshots' node coordinate)"),
        _col("PHASE", 23, "1", "node set: 0 solid (or one-phase mixture), 1 pore fluid", dtype="int8",
             kind="constant", key="phase", snapshot="phase", note="sph.SOLID = 0.0, sph.FLUID = 1.0; every "
             "row is SOLID in 1P and 1P+pwp; read by every neighbour pass (sums run over the own set)"),
        _col("HS", 24, "m", "vertical solid phase height hs at the node", kind="derived", levels="2P",
             note="twophase.phase_state; 0 otherwise"),
        _col("HW", 25, "m", "vertical fluid phase height hw at the node", kind="derived", levels="2P",
             note="twophase.phase_state; 0 otherwise"),
        _col("POR", 26, "1", "porosity n = hw / (hs + hw), held >= n_min", kind="derived", levels="2P",
             key="porosity", snapshot="porosity",
             note="twophase.phase_state; in the other levels the material's porosity (0 if it gives none)"),
        _col("SAT", 27, "1", "relative height a of the saturated lower layer", kind="derived", levels="2P",
             snapshot="saturated_fraction", note="twophase.phase_state (thesis eq. 4.5); 1 in the other levels"),
        _col("DPM", 28, "Pa", "depth-mean excess pore pressure", kind="derived", levels="pwp",
             note="from the node's column after each step; fluid rows hold the solid set's value; 0 without "
             "pore pressure"),
        _col("OVX", 29, "m s-1", "x component of the relative velocity w = vs - vw interpolated at the node",
             kind="scratch", levels="2P", note="written and read within one two-phase half kick (trial "
             "velocities, docs/model.md §4.3)"),
        _col("OVY", 30, "m s-1", "y component of the relative velocity w = vs - vw interpolated at the node",
             kind="scratch", levels="2P", note="as OVX"),
        _col("QB", 31, "m s-1", "basal Darcy flux through a drainage screen", kind="derived", levels="pwp",
             note="solid rows over a screen, from the column (0 elsewhere); fluid rows hold the solid set's "
             "value, which drains them (docs/model.md §6)"),
        _col("RH", 32, "1", "index of the node's basal law in Physics(rheologies=[...])", dtype="int64",
             kind="constant", note="0 unless NodeSet.rheology_index is given; picks a row of the kernels' "
             "rheology table"),
    ),
    ("name", "index", "stored", "dtype", "unit", "levels", "kind", "meaning", "key", "snapshot", "note"),
)

TOTALS = Table(
    "Totals",
    "The ``counters.totals`` array (float64; ``records.Counters``) that ``stepper.advance`` updates and ``simulate`` "
    "reads between chunks: volumes and energies, cumulative over the run unless said otherwise.",
    (
        Field("C_VOLUME_LEFT", 0, "m3", "volume of the nodes that left the terrain", note="volume['left_terrain']"),
        Field("C_PEAK_KE", 1, "m5 s-2", "largest kinetic energy per density so far, max of sum 1/2 m s^2",
              note="for Stopping.kinetic_energy_fraction"),
        Field("C_KE", 2, "m5 s-2", "kinetic energy per density after the last step, sum 1/2 m s^2"),
        Field("C_PREV_KE", 3, "m5 s-2", "kinetic energy per density after the step before the last"),
        Field("C_DRAINED", 4, "m3", "fluid volume drained through screens", levels="pwp", note="volume['drained']"),
        Field("C_ENTRAINED", 5, "m3", "bed volume entrained by erosion", note="volume['entrained']; 0 without "
              "erosion"),
        Field("C_INFLOW_VOLUME", 6, "m3", "volume the inflow rows have brought in so far",
              note="volume['inflow']; part of volume['released']"),
    ),
    ("name", "index", "stored", "dtype", "unit", "levels", "meaning", "note"),
)

COUNTS = Table(
    "Counts",
    "The ``counters.counts`` array (int64; ``records.Counters``) that ``stepper.advance`` updates and ``simulate`` "
    "reads between chunks: node counts, cumulative over the run unless said otherwise.",
    (
        Field("C_MOVING", 0, "1", "live nodes with a speed > 0 after the last step", dtype="int64", stored="int64",
              note="for Stopping.at_rest"),
        Field("C_NODES_LEFT", 1, "1", "nodes that left the terrain", dtype="int64", stored="int64",
              note="volume['nodes_left_terrain']"),
        Field("C_INFLOW_NODES", 2, "1", "inflow rows that have entered the run so far", dtype="int64",
              stored="int64",
              note="the next waiting row is the first inflow row plus this (inflow.enter_rows); 0 without inflow"),
        Field("C_SPLITS", 3, "1", "nodes split in two at a thin front so far", dtype="int64", stored="int64",
              note="refine.split_rows; each adds one live row"),
        Field("C_SPLITS_REFUSED", 4, "1", "splits not made because the reserve rows were used up",
              dtype="int64", stored="int64", note="refine.split_rows; attrs['splits_refused']"),
        Field("C_MERGES", 5, "1", "pairs of compressed nodes merged into one so far", dtype="int64", stored="int64",
              note="refine.merge_rows; 1P runs; each removes one live row"),
        Field("C_NEXT_ID", 6, "1", "the ID the next daughter of a split takes", dtype="int64", stored="int64",
              note="starts at the rows' count; IDs are never reused, so snapshots and checkpoints tell nodes apart"),
    ),
    ("name", "index", "stored", "dtype", "unit", "levels", "meaning", "note"),
)

STATUS = Table(
    "Status codes",
    "Why ``stepper.advance`` returned; ``SimulationResult.status`` holds the text of the code the run ended on.",
    (
        Field("REACHED_TIME", 0, "1", "the chunk's stop time (a snapshot, an observation or the end time) was "
              "reached", text="reached end time"),
        Field("AT_REST", 1, "1", "no live node moves (Stopping.at_rest)", text="all nodes at rest"),
        Field("ENERGY_DECAYED", 2, "1", "the kinetic energy fell below Stopping.kinetic_energy_fraction of its "
              "peak, and is falling", text="kinetic energy below threshold"),
        Field("ALL_LEFT", 3, "1", "no live node is left", text="all nodes left the terrain"),
        Field("STEP_LIMIT", 4, "1", "the chunk's step budget ran out (simulate goes on) or max_steps was reached",
              text="step limit"),
        Field("NOT_FINITE", 5, "1", "a position or speed turned NaN or inf (simulate raises SolverError)",
              text="non-finite state"),
    ),
    ("name", "index", "text", "meaning"),
)

MAP_LAYERS = Table(
    "Map layers",
    "The layers of the running-maxima array ``acc`` (ny, nx, NLAYER) of ``debrisflow.maps``, in the order of the "
    "maps ``Dataset``; ``acc`` holds SI values, the map holds them times ``scale`` in ``unit``.",
    (
        Field("MAX_HEIGHT", 0, "m", "maximum over time of the bed-normal flow height", key="max_flow_height"),
        Field("MAX_SPEED", 1, "m s-1", "maximum over time of the depth-averaged flow speed", key="max_flow_speed"),
        Field("MAX_PRESSURE", 2, "kPa", "maximum over time of the dynamic impact pressure rho |v|^2",
              key="max_impact_pressure", scale=1e-3),
        Field("ARRIVAL", 3, "s", "first time the flow height exceeds the arrival threshold", key="arrival_time",
              note="+inf in acc until reached, NaN in the map"),
        Field("FINAL_HEIGHT", 4, "m", "bed-normal flow height at the end of the run", key="deposit_height"),
        Field("EROSION_DEPTH", 6, "m", "depth of bed entrained by the flow (vertical; 0 without erosion)",
              key="erosion_depth"),
        Field("MAX_DPB", 5, "kPa", "maximum over time of the basal excess pore pressure (0 without pore pressure; "
              "negative values over drained screens are not kept)", key="max_basal_excess_pore_pressure",
              scale=1e-3, levels="pwp"),
    ),
    ("name", "index", "key", "unit", "scale", "levels", "meaning", "note"),
)

TABLES = (NODE_COLUMNS, TOTALS, COUNTS, STATUS, MAP_LAYERS)

#: The node dicts' keys (observer state, ``SimulationResult.final_nodes()``) -> their column.
NODE_KEYS: dict[str, Field] = {f.key: f for f in NODE_COLUMNS if f.key is not None}
#: The snapshot variables (``SimulationResult.snapshots``) -> their column.
SNAPSHOT_FIELDS: dict[str, Field] = {f.snapshot: f for f in NODE_COLUMNS if f.snapshot is not None}


def _cell(value) -> str:
    text = "" if value is None else (f"{value:g}" if isinstance(value, float) else str(value))
    return text.replace("|", "\\|")


def markdown() -> str:
    """``docs/fields.md``: every table as Markdown (what ``python -m debrisflow.cli fields`` prints)."""
    out = [
        "# The solver's state: fields, counters, codes and layers",
        "",
        "Generated from `debrisflow/fields.py` by `python -m debrisflow.cli fields > docs/fields.md`; do not edit "
        "by hand (`tests/debrisflow/test_fields.py` compares this file with the tables). The kernels have these values "
        "compiled in; numba's cache does not see `fields.py` change, so `debrisflow._jit` drops the cached kernels "
        "at import when it (or a kernel module) changed.",
        "",
        "Levels (docs/model.md §2): " + "; ".join(f"`{k}` = {', '.join(v)}" for k, v in LEVEL_GROUPS.items())
        + ". A column outside its levels holds the constant its note gives.",
        "",
        "Kinds of node column:",
        "",
    ]
    out += [f"- `{k}`: {v}" for k, v in KINDS.items()]
    for table in TABLES:
        out += ["", f"## {table.title}", "", table.doc, "",
                "| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
        for f in table:
            out.append("| " + " | ".join(_cell(getattr(f, c)) for c in table.columns) + " |")
    out += _records_markdown()
    return "\n".join(out) + "\n"


def _records_markdown() -> list[str]:
    """The kernel records of ``debrisflow.records``: each with its fields, in order, and its docstring."""
    import inspect

    from . import records

    out = ["", "## Kernel records", "", " ".join(inspect.getdoc(records).split("\n\n")[0].split()), "",
           "| record | fields | what it holds |", "|---|---|---|"]
    for name in records.__all__:
        record = getattr(records, name)
        if not isinstance(record, type):
            continue
        doc = " ".join(inspect.getdoc(record).split())
        out.append(f"| `{name}` | " + ", ".join(f"`{f}`" for f in record._fields) + f" | {_cell(doc)} |")
    return out
