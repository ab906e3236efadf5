"""The state layer's tables (debrisflow.fields) against the code that uses them, docs/fields.md and hazard's imports.

- ``docs/fields.md`` is what ``python -m debrisflow.cli fields`` prints now;
- every table's indices are unique and 0..len-1, every entry has a unit and a meaning, node columns a known kind,
  level group and dtype;
- every constant the kernels import from ``sph``, ``stepper``, ``maps`` and ``twophase`` is a table entry with the
  same value (so the tables are the layout, not a description of it);
- the snapshot variables and the observer's node dict take names, units and dtypes from the table;
- ``hazard/`` imports only ``debrisflow``'s public API.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import numpy as np
import pytest

import debrisflow
from debrisflow import fields
from debrisflow.cli import main as cli_main
from debrisflow.columns import screen_labels
from debrisflow.simulation import node_state_dict

ROOT = Path(__file__).resolve().parents[2]
# module -> the tables whose constants it defines
OWNERS = {"debrisflow.sph": (fields.NODE_COLUMNS,), "debrisflow.stepper": (fields.STATUS, fields.TOTALS, fields.COUNTS),
          "debrisflow.maps": (fields.MAP_LAYERS,)}
# the size constants each owner defines next to its table
SIZES = {"debrisflow.sph": {"NCOL": fields.NODE_COLUMNS},
         "debrisflow.stepper": {"NTOTAL": fields.TOTALS, "NCOUNT": fields.COUNTS},
         "debrisflow.maps": {"NLAYER": fields.MAP_LAYERS}}


def test_committed_doc_is_the_generated_one(capsys):
    assert cli_main(["fields"]) == 0
    printed = capsys.readouterr().out
    assert printed == fields.markdown()
    committed = (ROOT / "docs" / "fields.md").read_text(encoding="utf-8")
    assert committed == printed, "docs/fields.md is stale: python -m debrisflow.cli fields > docs/fields.md"


@pytest.mark.parametrize("table", fields.TABLES, ids=lambda t: t.title)
def test_indices_are_unique_and_dense_and_every_entry_is_documented(table):
    assert sorted(f.index for f in table) == list(range(len(table)))
    assert len(set(table.names)) == len(table)
    for f in table:
        assert f.unit.strip(), f"{table.title} {f.name}: no unit"
        assert len(f.meaning.strip()) > 10, f"{table.title} {f.name}: no meaning"
        assert f.levels in fields.LEVEL_GROUPS, f"{f.name}: levels {f.levels!r}"
        logical, stored = np.dtype(f.dtype), np.dtype(f.stored)  # both real numpy type names
        assert logical.kind in "biuf" and stored.kind in "biuf", f"{table.title} {f.name}: {f.dtype} / {f.stored}"
        assert logical.name == f.dtype and stored.name == f.stored, f"{f.name}: not a canonical name"
        # the stored type holds every value of the logical one; integers in a float column are exact to 2^53 (IDs
        # and counts stay far below), flags and codes (bool, int8) exactly
        if stored.kind == "f" and logical.kind in "biu":
            assert np.finfo(stored).nmant >= 52 or logical.itemsize == 1, f"{f.name}: {f.dtype} in {f.stored}"
        else:
            assert np.can_cast(logical, stored, casting="safe"), f"{f.name}: {f.dtype} is not safe in {f.stored}"


def test_node_columns_say_their_kind_and_store_integers_as_float():
    for f in fields.NODE_COLUMNS:
        assert f.kind in fields.KINDS, f.name
        assert f.stored == "float64", f.name  # the row array is one float64 array (for now)
    integral = {f.name for f in fields.NODE_COLUMNS if f.dtype != "float64"}
    assert integral == {"ALIVE", "ID", "PHASE", "RH"}


@pytest.mark.parametrize("module", sorted(OWNERS))
def test_the_owners_constants_are_the_tables(module):
    mod = importlib.import_module(module)
    for table in OWNERS[module]:
        for f in table:
            value = getattr(mod, f.name)
            assert type(value) is int and value == f.index, f"{module}.{f.name} = {value!r}, table {f.index}"
    for name, table in SIZES[module].items():
        assert getattr(mod, name) == len(table)
    if module == "debrisflow.stepper":
        assert mod.STATUS_NAMES[mod.NOT_FINITE] == "non-finite state"
        assert mod.STATUS_NAMES == tuple(f.text for f in fields.STATUS.in_index_order())
    if module == "debrisflow.maps":
        assert list(mod.OUTPUTS) == [f.key for f in fields.MAP_LAYERS]
        pressure = fields.MAP_LAYERS["MAX_PRESSURE"]
        assert mod.OUTPUTS["max_impact_pressure"] == (mod.MAX_PRESSURE, "kPa", pressure.meaning, 1e-3)
        assert debrisflow.MAP_OUTPUTS is mod.OUTPUTS


def _imported_constants(path: Path) -> list[tuple[str, str]]:
    """``(module, name)`` for every upper-case name ``path`` imports from a table owner (``from .sph import X``)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            module = node.module if node.level == 0 else "debrisflow." + node.module
            if module in OWNERS:
                found += [(module, a.name) for a in node.names if a.name.isupper()]
    return found


def test_every_constant_the_kernels_import_is_in_a_table():
    known = {name for tables in OWNERS.values() for t in tables for name in t.names}
    sizes = {name for s in SIZES.values() for name in s}
    # not layout: phase values, the status words, and the stepper's tuning constants
    other = {"SOLID", "FLUID", "STATUS_NAMES", "HV_FLOOR", "ELL_GROWTH", "MIN_FLUID_VOLUME", "SIGMA2D", "SIGMA1D",
             "OUTPUTS", "PHASE_FLOOR", "DARCY", "ANDERSON_JACKSON",
             # the pair passes' compact copies: lists of node columns (checked below), not a layout of their own
             "HEIGHT_FIELDS", "PRESSURE_FIELDS", "VELOCITY_FIELDS", "NPF"}
    used = [(m, n) for p in sorted((ROOT / "debrisflow").glob("*.py")) for m, n in _imported_constants(p)]
    assert len(used) > 50  # the kernels import dozens; none found means the scan broke
    unknown = sorted({n for _, n in used} - known - sizes - other)
    assert not unknown, f"constants outside the tables: {unknown}"


def test_the_pair_copies_start_with_what_every_pair_reads():
    """``sph.pair`` reads x, y, ℓ from columns 0-2 of the compact copy and the passes the volume from 3; every
    layout holds them there and fits ``NPF``."""
    from debrisflow import sph

    for layout in (sph.HEIGHT_FIELDS, sph.PRESSURE_FIELDS, sph.VELOCITY_FIELDS):
        assert layout[:4] == (sph.X, sph.Y, sph.ELL, sph.VOL) and len(layout) <= sph.NPF
    # what the passes read past column 3, by name
    assert sph.HEIGHT_FIELDS[4:] == (sph.DPM, sph.DPB, sph.QB)
    assert sph.PRESSURE_FIELDS[4:] == (sph.HV, sph.H, sph.PRES, sph.VX, sph.VY, sph.POR)
    assert sph.VELOCITY_FIELDS[4:6] == (sph.VX, sph.VY)


def test_snapshot_variables_take_names_and_units_from_the_table():
    from debrisflow.simulation import _snapshot_dataset
    from debrisflow.sph import ALIVE, ID, NCOL, PHASE, X

    rows = np.zeros((3, NCOL))
    rows[:, ALIVE] = [1.0, 0.0, 1.0]
    rows[:, ID] = [2, 0, 1]
    rows[:, X] = [5.0, 6.0, 7.0]
    rows[:, PHASE] = 1.0
    ds = _snapshot_dataset([(0.0, rows, None), (1.0, rows, None)], 3)
    assert set(ds.data_vars) == set(fields.SNAPSHOT_FIELDS)
    for name, f in fields.SNAPSHOT_FIELDS.items():
        assert ds[name].attrs["units"] == f.unit and ds[name].attrs["long_name"] == f.meaning
    np.testing.assert_array_equal(ds.x.values[1], [np.nan, 7.0, 5.0])  # by id; node 0 had left
    assert ds.phase.values[0, 2] == 1.0


def test_node_dicts_take_keys_and_logical_dtypes_from_the_table():
    from debrisflow.sph import ALIVE, ID, NCOL, PHASE, VOL

    rows = np.zeros((2, NCOL))
    rows[:, ALIVE] = 1.0
    rows[:, ID] = [4, 7]
    rows[:, PHASE] = [0.0, 1.0]
    rows[:, VOL] = [0.5, 1.5]
    state = node_state_dict(rows)
    assert set(state) == set(fields.NODE_KEYS) >= {"id", "phase", "x", "y", "vx", "vy", "speed", "height", "volume"}
    assert state["id"].dtype == np.int64 and list(state["id"]) == [4, 7]
    assert state["phase"].dtype == np.int8 and list(state["phase"]) == [0, 1]
    assert list(state["volume"]) == [0.5, 1.5]
    state["volume"][0] = 9.0
    assert rows[0, VOL] == 0.5  # copies


def test_screen_labels_stay_integers():
    labels = np.array([[0, 2], [1, 0]], dtype=np.int32)
    grid, n = screen_labels(labels, (2, 2))
    assert grid.dtype == np.int64 and n == 3 and grid.tolist() == [[0, 2], [1, 0]]
    grid, n = screen_labels(np.array([[True, False], [False, False]]), (2, 2))
    assert grid.dtype == np.int64 and n == 2
    grid, n = screen_labels(np.array([[0.0, 3.0], [0.0, 0.0]]), (2, 2))
    assert grid.dtype == np.int64 and n == 4
    grid, n = screen_labels(None, (2, 2))
    assert grid.dtype == np.int64 and grid.shape == (1, 1) and n == 1
    for bad in (np.array([[0.5, 0.0], [0.0, 0.0]]), np.array([[-1, 0], [0, 0]]), np.full((2, 2), np.nan)):
        with pytest.raises(debrisflow.InputError, match="non-negative integer labels"):
            screen_labels(bad, (2, 2))
    with pytest.raises(debrisflow.InputError, match="differs from the terrain"):
        screen_labels(labels, (3, 2))


# ------------------------------------------------------------------------------------------- hazard's imports
def debrisflow_names(tree: ast.AST) -> set[str]:
    """The ``debrisflow`` names a module uses: ``from debrisflow import a`` gives ``a``; ``import debrisflow.b``
    and ``from debrisflow.b import c`` give ``b``; ``debrisflow.d`` (attribute of the imported package) gives
    ``d``; ``from debrisflow import e as f`` then ``f.g``... gives ``e``."""
    names: set[str] = set()
    aliases = {"debrisflow"}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "debrisflow" or a.name.startswith("debrisflow."):
                    parts = a.name.split(".")
                    if len(parts) > 1:
                        names.add(parts[1])
                    if a.asname and len(parts) == 1:
                        aliases.add(a.asname)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            parts = node.module.split(".")
            if parts[0] != "debrisflow":
                continue
            if len(parts) > 1:
                names.add(parts[1])
            else:
                names.update(a.name for a in node.names)
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases:
            names.add(node.attr)
    return names


def test_the_scanner_sees_every_form_of_use():
    tree = ast.parse("import debrisflow\nimport debrisflow.maps\nfrom debrisflow.sph import X\n"
                     "from debrisflow import resources as core, Terrain\nimport debrisflow as df\n"
                     "def f():\n    return debrisflow.simulation.interpolate, df.stepper\n")
    assert debrisflow_names(tree) == {"maps", "sph", "resources", "Terrain", "simulation", "stepper"}


def test_hazard_imports_only_the_public_api():
    public = set(debrisflow.__all__) | set(debrisflow.PUBLIC_MODULES)
    for name in debrisflow.__all__:
        assert hasattr(debrisflow, name), name
    for name in debrisflow.PUBLIC_MODULES:
        importlib.import_module(f"debrisflow.{name}")
    used: dict[str, set[str]] = {}
    for path in sorted((ROOT / "hazard").rglob("*.py")):
        for name in debrisflow_names(ast.parse(path.read_text(encoding="utf-8"))):
            used.setdefault(name, set()).add(str(path.relative_to(ROOT)))
    assert {"simulate", "Terrain", "resources"} <= set(used)  # hazard uses the core; none found: the scan broke
    private = {name: sorted(files) for name, files in used.items() if name not in public}
    assert not private, f"hazard uses debrisflow internals: {private}"


def test_stale_kernel_cache_goes_when_a_source_changes(tmp_path):
    """numba checks a cached kernel against its own file only; debrisflow._jit drops the package's whole cache
    (only numba's .nbi/.nbc files) when any source changed since the cache was stamped."""
    from debrisflow import _jit

    pkg = tmp_path / "pkg"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "a.py").write_text("from ._jit import kernel\n")
    (pkg / "b.py").write_text("from ._jit import kernel\ny = 2\n")
    cached = [pkg / "__pycache__" / n for n in ("a.f-1.py311.nbi", "a.f-1.py311.1.nbc")]
    other = pkg / "__pycache__" / "a.cpython-311.pyc"
    for p in cached + [other]:
        p.write_bytes(b"cache")
    assert _jit.refresh_stale_cache(pkg) == 2  # no stamp yet: the cache may be from any sources
    assert not any(p.exists() for p in cached) and other.exists()
    for p in cached:
        p.write_bytes(b"cache")
    assert _jit.refresh_stale_cache(pkg) == 0  # the sources are the stamped ones: kept
    assert all(p.exists() for p in cached)
    (pkg / "b.py").write_text("from ._jit import kernel\ny = 3\n")  # a module the cached kernel calls changed
    assert _jit.refresh_stale_cache(pkg) == 2
    assert not any(p.exists() for p in cached) and other.exists()
    (pkg / "notes.py").write_text("z = 1\n")  # not a kernel module: its edits keep the cache
    for p in cached:
        p.write_bytes(b"cache")
    assert _jit.refresh_stale_cache(pkg) == 0


@pytest.mark.parametrize("model", ["1P", "2P+pwp"])
def test_a_runs_node_table_is_one_contiguous_array_per_field(model):
    """The kernels index ``nodes[i, FIELD]``; in a run the table is column-major, so every field is one
    contiguous array (structure of arrays: a per-node pass streams just the fields it reads)."""
    from debrisflow.bench import bench_setup, spreading_scene
    from debrisflow.build import build_run
    from debrisflow.config import Numerics, Output, Physics, Stopping
    from debrisflow.refine import split_reserve
    from debrisflow.sph import NCOL, X

    material, pp, two = bench_setup(model)
    terrain, nodes = spreading_scene(400)
    run = build_run(terrain, nodes, material, 1.0, Physics(model=model, pore_pressure=pp, two_phase=two), Numerics(),
                    Output(), Stopping(), None)
    rows = run.rows
    assert rows.shape[1] == NCOL and rows.flags.f_contiguous
    assert rows[:, X].flags.c_contiguous
    live = nodes.count * (2 if model.startswith("2P") else 1)
    # the one-phase levels keep free rows for the nodes that split at thin fronts (debrisflow.refine)
    assert rows.shape[0] == live + (0 if model.startswith("2P") else split_reserve(live, Numerics()))
