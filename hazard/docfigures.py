"""The figures the user guide quotes from runs, generated into ``docs/*.md`` (and the README, which repeats a few)
between markers.

A figure is a block of a page between ``<!-- figure:NAME:start ... -->`` and ``<!-- figure:NAME:end -->``; its text
is made here from what the code computes, never typed by hand. Two kinds:

- **Fast** figures come from one run of the Kot demo (``debrisflow demo``): its result table, its estimate line,
  a ``summary.json`` excerpt and the intensity zones of its maps. ``python -m hazard.docfigures`` runs the demo
  (or reads a demo's output folder, ``--from DIR``) and rewrites them; the test suite checks them against its own
  demo run (``tests/hazard/test_docfigures.py``).
- **Slow** figures need runs of their own (the demo without screens, its variants, the event of the
  back-analysis example, the convergence study, the benchmark, the seed's chapter-4 screens clogged). ``python -m hazard.docfigures --slow`` runs them
  and stores what they measured, with the version, commit and machine, in ``docs/figures.json``; each block is
  rendered from that file and carries the provenance line. The default test suite checks that every block is
  the rendering of the file; ``python -m pytest -m study tests/hazard/test_docfigures.py`` runs them again and compares.

The comparison (:func:`compare`): the text with its numbers taken out must be the same, and every number must
agree within :data:`TOLERANCE` relative, or half a unit of its last digit shown, whichever is larger.
Machine-dependent parts (wall and CPU times, throughput, the time estimate's seconds) are left out of it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
SLOW_DATA = DOCS / "figures.json"

#: Relative tolerance of a figure against a fresh run: 0.5 %. A run repeated on the same code and machine gives
#: the same digits (small flows step on one thread); the margin covers other CPUs and library versions.
TOLERANCE = 5e-3

START = re.compile(r"<!-- figure:(?P<name>[\w-]+):start[^>]*-->\n")
NUMBER = re.compile(r"(?<![\w.#])-?\d[\d,]*(?:\.\d+)?(?:e[-+]?\d+)?(?![\w])")
HASH = re.compile(r"\b[0-9a-f]{64}\b")
#: Machine-dependent parts, left out of the comparison.
MACHINE = [re.compile(p) for p in (r"~[\d.,]+ ?(?:s|min|h) on \d+ core\(s\)", r"(?m)^ *(?:wall time|CPU time).*$",
                                   r"(?m)^\| \S+ \| [\d,]+ \| \d+ \| [\d.]+ \| [\d.]+ M \|.*$")]
DEMO_DIR_SHOWN = "/home/me/debrisflow-out"


# ------------------------------------------------------------------------------------------------ blocks
def blocks(text: str) -> dict[str, str]:
    """The figure blocks of a page: name -> the text between its markers."""
    out = {}
    for m in START.finditer(text):
        end = text.index(f"<!-- figure:{m['name']}:end -->", m.end())
        out[m["name"]] = text[m.end():end]
    return out


def replace_block(text: str, name: str, body: str) -> str:
    m = next(m for m in START.finditer(text) if m["name"] == name)
    end = text.index(f"<!-- figure:{name}:end -->", m.end())
    return text[:m.end()] + body.rstrip("\n") + "\n" + text[end:]


def pages() -> list[Path]:
    """The pages that hold figures: the user guide's, then the README (which repeats a few of them)."""
    return sorted(DOCS.glob("*.md")) + [ROOT / "README.md"]


def doc_blocks() -> dict[str, tuple[Path, str]]:
    """Every figure block of the user guide: name -> (page, text); a block the README repeats is the guide's."""
    out = {}
    for page in pages():
        for name, body in blocks(page.read_text(encoding="utf-8")).items():
            out.setdefault(name, (page, body))
    return out


def readme_blocks() -> dict[str, str]:
    """The figure blocks the README repeats: name -> text."""
    return blocks((ROOT / "README.md").read_text(encoding="utf-8"))


def _numbers_out(text: str) -> tuple[str, list[str]]:
    text = HASH.sub(lambda m: m[0].replace("0", "o"), text)  # a hash is text, not numbers (compared exactly)
    for pattern in MACHINE:
        text = pattern.sub("<machine>", text)
    return NUMBER.sub("#", text), NUMBER.findall(text)


def compare(shown: str, fresh: str, rel: float = TOLERANCE) -> list[str]:
    """What differs between a figure as ``shown`` and as a ``fresh`` run renders it (empty: they agree)."""
    words_a, nums_a = _numbers_out(shown)
    words_b, nums_b = _numbers_out(fresh)
    if words_a != words_b:
        a, b = words_a.splitlines(), words_b.splitlines()
        diff = next((f"shown {x!r}, now {y!r}" for x, y in zip(a, b, strict=False) if x != y), f"{len(a)} lines, now {len(b)}")
        return [f"text differs: {diff}"]
    problems = []
    for a, b in zip(nums_a, nums_b, strict=False):
        x, y = float(a.replace(",", "")), float(b.replace(",", ""))
        digits = a.replace(",", "").split("e")[0]
        half_unit = 0.5 * 10.0 ** -(len(digits.split(".")[1]) if "." in digits else 0)
        if "e" in a:
            half_unit *= 10.0 ** int(a.split("e")[1])
        if abs(x - y) > max(rel * abs(y), half_unit) + 1e-12:
            problems.append(f"{a} shown, {b} now")
    return problems


# ------------------------------------------------------------------------------------------------ fast
def _read_run(folder: Path) -> tuple[dict, object]:
    import xarray as xr

    summary = json.loads((folder / "summary.json").read_text())
    with xr.open_dataset(folder / "hazard.nc", decode_coords="all") as ds:
        maps = ds.load()
    return summary, maps


def fast_figures(folder) -> dict[str, str]:
    """The fast figures from a demo's output folder (read only)."""
    from .scene.intensity import format_areas
    from .pipeline.outputs import format_table
    from .pipeline.resources import Estimate
    from .studies.zones import written_line, zones_of

    summary, maps = _read_run(Path(folder))
    table = "\n".join(line for line in format_table(summary).splitlines() if not line.lstrip().startswith("wall time"))
    notes = "\n".join(f"  note: {n}" for n in summary.get("notes", []))
    e = summary["estimate"]
    estimate = Estimate(nodes=e["nodes"], model=e["model"], column_points=0, memory_bytes=e["memory_bytes"],
                        steps=e["steps"], seconds=e["seconds"], cores=e["cores"]).describe()
    z = zones_of(maps.drop_vars([v for v in ("intensity_class", "hazard_level") if v in maps]), None,
                 return_period=100)
    areas = z.summary["intensity_area_m2"]
    reached = sum(areas.values())
    high = areas.get("high", 0.0)
    v, n = summary["volumes_m3"], summary["nodes"]
    excerpt = {
        "output_dir": DEMO_DIR_SHOWN,
        "scene_hash": summary["scene_hash"],
        "model": {"level": summary["model"]["level"], "reason": summary["model"]["reason"]},
        "nodes": {k: n[k] for k in ("count", "spacing_m", "final") if k in n},
        "volumes_m3": {k: round(v[k], 2) for k in ("released", "entrained", "drained", "left_terrain", "final")},
        "runout": {k: round(val, 2) for k, val in summary["runout"].items() if isinstance(val, float)},
        "run": {k: summary["run"][k] for k in ("status", "simulated_time_s", "steps")},
        "checkpoints": summary["checkpoints"],
        "screens": [{k: (round(s[k], 2) if isinstance(s[k], float) else s[k])
                     for k in ("name", "crossed_volume_m3", "drained_volume_m3")} for s in summary["screens"]],
        "notes": summary["notes"],
    }
    lines = ["{"] + [f"  {json.dumps(k)}: {json.dumps(val, ensure_ascii=False)}," for k, val in excerpt.items()]
    lines[-1] = lines[-1].rstrip(",")
    lines.append("}")
    return {
        "demo-intro": (f"The level chosen is `{summary['model']['level']}` ({summary['model']['reason']}): "
                       f"{n['count']:,} nodes at {n['spacing_m']:g} m, {summary['run']['steps']:,} steps to "
                       f"{summary['run']['simulated_time_s']:,.0f} s; {v['released']:,.0f} m³ released and "
                       f"{v['entrained']:,.0f} m³ entrained.\n"),
        "demo-table": "```\n" + table + ("\n" + notes if notes else "") + "\n```\n",
        "demo-estimate": "```\n  " + estimate + "\n```\n",
        "demo-summary": "```json\n" + "\n".join(lines) + "\n```\n",
        # the demo's folder holds its quicklook and its scene is there: the command redraws the quicklook
        "zones-demo": ("```\nzones of " + DEMO_DIR_SHOWN + "\n" + format_areas(z.summary) + "\n"
                       + written_line(z, True) + "\n```\n"),
        "zones-share": (f"Of the {reached:,.0f} m² the demo's flow reached, {high:,.0f} m² "
                        f"({100 * high / reached:.0f} %) is of high intensity — deeper than 1 m and faster than "
                        f"1 m/s at some time — and {areas.get('medium', 0.0):,.0f} m² medium: the fringe of the "
                        "track and of the release area and the thin layers that crept on below the screens; as a "
                        "100-year scenario (probability class \"medium\") "
                        "the high intensity is red and the medium blue.\n"),
    }


def run_demo(folder: Path) -> Path:
    """``debrisflow demo --out folder`` as a user runs it; returns the folder."""
    p = subprocess.run([sys.executable, "-m", "hazard.cli", "demo", "--out", str(folder), "--quiet"],
                       capture_output=True, text=True, check=False)
    if p.returncode != 0:
        raise RuntimeError(f"debrisflow demo failed ({p.returncode}): {p.stderr[-2000:]}")
    return folder


# ------------------------------------------------------------------------------------------------ slow
def _kot(name: str = "scene.toml"):
    from .scene.demo import data_dir
    from .scene.scene import Scene

    return Scene.from_toml(data_dir() / name)


#: Runs already made by this process, by scene hash: the demo is a column of three tables, and it runs to rest.
_RUNS: dict[str, dict] = {}


def _run(scene) -> dict:
    """A run's summary and its area above 30 kPa (m²); a scene already run in this process is not run again (a
    run repeated on the same code and machine gives the same digits)."""
    key = scene.hash()
    if key not in _RUNS:
        _RUNS[key] = _run_once(scene)
    return json.loads(json.dumps(_RUNS[key]))


def _run_once(scene) -> dict:
    import numpy as np

    from .pipeline.run import run_scene

    res = run_scene(scene)
    x, y = res.maps["x"].values, res.maps["y"].values
    cell = abs(float(x[1] - x[0]) * float(y[1] - y[0]))
    s = dict(res.summary)
    s["pressure_area_30kPa_m2"] = float(np.sum(res.maps["max_impact_pressure"].values > 30.0) * cell)
    keep = ("volumes_m3", "peaks", "runout", "checkpoints", "screens", "run", "nodes", "inflow", "notes")
    return {k: s[k] for k in keep if k in s} | {"pressure_area_30kPa_m2": s["pressure_area_30kPa_m2"]}


def slow_demo_screens() -> dict:
    scene = _kot()
    return {"with": _run(scene), "without": _run(scene.replace(screens=None))}


def slow_demo_hydrograph() -> dict:
    return {"block": _run(_kot()), "hydrograph": _run(_kot("scene_hydrograph.toml"))}


def slow_demo_measures() -> dict:
    return {"demo": _run(_kot()), "measures": _run(_kot("scene_measures.toml"))}


def slow_fit_event() -> dict:
    scene = _kot().replace(node_spacing=8.0)
    return {"event": _run(scene.replace(friction_angle=27.0, snapshot_times=[]))}


#: The demo question as docs/studies.md asks it: 20 m screens at four stations along the lower track and every
#: pair, at 8 m node spacing, run to rest and cut at 150 s.
ENSEMBLE_STATIONS = (1000, 1100, 1200, 1300)
ENSEMBLE_OFFSETS = (61, 53, 53, 48)
ENSEMBLE_SPACING = 8.0


def slow_ensemble_demo() -> dict:
    from .studies.candidates import path_line_of
    from .studies.ensemble import run_ensemble
    from .studies.placements import along_path

    scene = _kot().replace(node_spacing=ENSEMBLE_SPACING)
    line, crs = path_line_of(scene)
    candidates = along_path(line, list(ENSEMBLE_STATIONS), length=20, width=90, crs=crs,
                            offset=list(ENSEMBLE_OFFSETS))
    candidates["hydraulic_conductivity"] = 1e-3
    out = {}
    for label, sc in (("rest", scene), ("cut", scene.replace(end_time=CONVERGENCE_END_TIME))):
        with tempfile.TemporaryDirectory() as tmp:
            res = run_ensemble(sc, candidates, max_screens=2, out_dir=Path(tmp) / "ens", progress=False)
            ds = res.scenarios
            out[label] = {"passed": {str(k): float(v) for k, v in zip(ds["screens"].values,
                                                                      ds["volume_passed"].values, strict=True)},
                          "status": sorted({str(v) for v in ds["status"].values}),
                          "notes": sorted({str(n) for n in ds["notes"].values})}
    return out


#: The screens of the clogging figure: the demo's two, draining through a filter cake ten times as permeable as the
#: debris (k_s = 1e-5 m/s, the column's k 1e-6 m/s, over d_s = 0.1 m: Bi = 100 f h/m, about 200 f over 2 m of
#: debris), at 8 m spacing.
CLOG_SCREENS = dict(screens_conductivity=1e-5, screens_filter_thickness=0.1)
CLOG_CONDITIONS = (("clean", 1.0), ("half clogged", 0.5), ("mostly clogged", 0.1))
#: The ensemble's clogging range: the open fraction of every candidate screen, uniform, a sample per member; seed 2,
#: whose four members span it (0.94, 0.93, 0.35, 0.24; seed 0 draws none below 0.38).
CLOG_RANGE = ("uniform", 0.02, 1.0)
CLOG_MEMBERS = 4
CLOG_SEED = 2


def slow_screen_clogging() -> dict:
    from .studies.candidates import path_line_of
    from .studies.ensemble import run_ensemble
    from .studies.placements import along_path

    scene = _kot().replace(node_spacing=ENSEMBLE_SPACING, snapshot_times=[])
    out = {"ideal": _run(scene), "none": _run(scene.replace(screens=None))}
    for label, f in CLOG_CONDITIONS:
        out[label] = _run(scene.replace(**CLOG_SCREENS, screens_open_fraction=f))
    # the layer's own k_s (1e-3 m/s) over the same thickness, mostly clogged
    out["open cake"] = _run(scene.replace(screens_filter_thickness=CLOG_SCREENS["screens_filter_thickness"],
                                          screens_open_fraction=CLOG_CONDITIONS[-1][1]))
    line, crs = path_line_of(scene)
    candidates = along_path(line, list(ENSEMBLE_STATIONS), length=20, width=90, crs=crs,
                            offset=list(ENSEMBLE_OFFSETS))
    with tempfile.TemporaryDirectory() as tmp:
        res = run_ensemble(scene.replace(**CLOG_SCREENS), candidates, max_screens=1, members=CLOG_MEMBERS,
                           parameters={"open_fraction": CLOG_RANGE}, seed=CLOG_SEED, out_dir=Path(tmp) / "ens",
                           progress=False)
    ds, r = res.scenarios, res.ranking
    out["ensemble"] = {
        "open_fraction": sorted({round(float(v), 4) for v in ds["param_open_fraction"].values}),
        "status": sorted({str(v) for v in ds["status"].values}),
        "ranking": [{k: (str(r[k].values[i]) if k == "placement" else float(r[k].values[i]))
                     for k in ("placement", "volume_passed", "objective_min", "objective_max", "margin",
                               "margin_worst", "runout", "rank")} for i in range(r.sizes["placement"])]}
    return out


#: The seed's chapter-4 screen-length study (docs/model.md §10) at the clogging figure's three conditions: one screen
#: for both permeabilities, a filter cake of k_s = 0.1 m/s over d_s = 0.1 m (conductance 1 /s: about the debris's own
#: k at VT = 1 m/s, 0.09 m/s, and 1e5 times it at VT = 1e-5 m/s), at the case's coarse spacing (dx = 0.5 m).
CH4_CLOG_SCREEN = dict(conductivity=0.1, thickness=0.1)
CH4_CLOG_DX = 0.5
CH4_CLOG_VT = (1.0, 1e-5)


def slow_seed_chapter4_clogging() -> dict:
    from debrisflow import ScreenDrainage
    from debrisflow.verification import CH4_SCREENS, seed_chapter4_run

    rows = []
    for vt in CH4_CLOG_VT:
        none = seed_chapter4_run(terminal_velocity=vt, dx=CH4_CLOG_DX)[1]
        conditions = [("ideal", 1.0, None)] + [(label, f, ScreenDrainage(open_fraction=f, **CH4_CLOG_SCREEN))
                                               for label, f in CLOG_CONDITIONS]
        for label, f, drainage in conditions:
            runout = [none] + [seed_chapter4_run(terminal_velocity=vt, screen_length=length, dx=CH4_CLOG_DX,
                                                 screen_drainage=drainage)[1] for length in CH4_SCREENS[1:]]
            rows.append({"terminal_velocity": vt, "condition": label, "open_fraction": f, "runout_m": runout})
    return {"lengths_m": list(CH4_SCREENS), "rows": rows}


def slow_convergence() -> dict:
    from .studies.convergence import map_lines, run_convergence

    with tempfile.TemporaryDirectory() as tmp:
        # at 150 s, as docs/convergence.md says: each of the three levels run to rest would cost the demo's ten
        # times over (`debrisflow run kot/scene.toml --convergence --end-time 150`)
        res = run_convergence(_kot().replace(run_end_time=CONVERGENCE_END_TIME), Path(tmp) / "study", levels=3,
                              progress=False)
        return {"table": res.table(), "maps": map_lines(res.maps)}


#: The end time (s) of the convergence figure's runs of the demo scene.
CONVERGENCE_END_TIME = 150.0


def slow_bench() -> dict:
    from debrisflow.bench import run_bench

    rows = run_bench(sizes=(10_000, 100_000), steps=(200, 60), csv_path=None, progress=None)
    return {"rows": [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]}


SLOW = {"demo-screens": slow_demo_screens, "demo-hydrograph": slow_demo_hydrograph,
        "demo-measures": slow_demo_measures, "fit-event": slow_fit_event,
        "convergence-demo": slow_convergence, "ensemble-demo": slow_ensemble_demo, "bench": slow_bench,
        "screen-clogging": slow_screen_clogging, "seed-chapter4-clogging": slow_seed_chapter4_clogging}


def _m3(v) -> str:
    return f"{v:,.0f} m³"


def _volumes(s) -> str:
    v = s["volumes_m3"]
    return f"{v['released']:,.0f} / {v['entrained']:,.0f} / {v['final']:,.0f} m³"


def _checkpoint(s) -> tuple[str, str]:
    c = s["checkpoints"][0] if s.get("checkpoints") else None
    if c is None:
        return "—", "—"
    passed = f"{c['volume_passed_m3']:,.0f} m³ ({100 * c['ratio_to_released']:.0f} % of released)"
    return passed, (f"{c['peak_speed_m_s']:.1f} m/s" if c["volume_passed_m3"] > 0 else "—")


def _screens(s) -> str:
    sc = s.get("screens") or []
    return " / ".join(f"{x['crossed_volume_m3']:,.0f}" for x in sc) + " m³" if sc else "—"


def _rows(runs: dict[str, dict], heads: list[str]) -> str:
    def row(label, f):
        return f"| {label} | " + " | ".join(f(s) for s in runs.values()) + " |"

    lines = ["| | " + " | ".join(heads) + " |", "|---" * (len(heads) + 1) + "|",
             row("released / entrained / final", _volumes),
             row("runout along the path line", lambda s: f"{s['runout']['runout_m']:,.0f} m"),
             row("affected area (max height ≥ 5 cm)", lambda s: f"{s['peaks']['affected_area_m2']:,.0f} m²"),
             row("area above 30 kPa", lambda s: f"{s['pressure_area_30kPa_m2']:,.0f} m²"),
             row("volume passed at the checkpoint", lambda s: _checkpoint(s)[0]),
             row("peak speed at the checkpoint", lambda s: _checkpoint(s)[1]),
             row("volume that crossed screen 1 / 2", _screens),
             row("max flow height, speed, impact pressure",
                 lambda s: f"{s['peaks']['max_flow_height_m']:.1f} m, {s['peaks']['max_flow_speed_m_s']:.1f} m/s, "
                           f"{s['peaks']['max_impact_pressure_kPa']:,.0f} kPa"),
             row("steps, simulated time", lambda s: f"{s['run']['steps']:,}, {s['run']['simulated_time_s']:,.0f} s "
                                                     f"({s['run']['status']})")]
    return "\n".join(lines) + "\n"


def render_slow(name: str, data: dict) -> str:
    if name == "demo-screens":
        return _rows(data, ["with the two screens", "without screens"])
    if name == "demo-hydrograph":
        return _rows(data, ["block release (the demo)", "hydrograph (`scene_hydrograph.toml`)"])
    if name == "demo-measures":
        return _rows(data, ["demo (`scene.toml`)", "with dam and resistance (`scene_measures.toml`)"])
    if name == "fit-event":
        s = data["event"]
        return (f"The event: runout {s['runout']['runout_m']:,.2f} m along the path line, affected area "
                f"{s['peaks']['affected_area_m2']:,.0f} m² ({s['run']['steps']:,} steps, {s['run']['status']}).\n")
    if name == "ensemble-demo":
        rest, cut = data["rest"]["passed"], data["cut"]["passed"]
        order = sorted(rest, key=lambda k: (k != "none", rest[k]))
        lines = [f"| placement | passed at the checkpoint, run to rest | cut at {CONVERGENCE_END_TIME:g} s |",
                 "|---|---|---|"]
        lines += [f"| {'no screen' if k == 'none' else k} | {_m3(rest[k])} | {_m3(cut.get(k, float('nan')))} |"
                  for k in order]
        return "\n".join(lines) + "\n"
    if name == "screen-clogging":
        return _clogging_tables(data)
    if name == "seed-chapter4-clogging":
        lengths = data["lengths_m"]
        heads = ["no screen" if v == 0 else f"{v:g} m screen" for v in lengths]
        lines = ["| VT | screen | open fraction | " + " | ".join(heads) + " |", "|---" * (len(heads) + 3) + "|"]
        for r in data["rows"]:
            vt = f"{r['terminal_velocity']:g}".replace("e-0", "e-")
            lines.append(f"| {vt} m/s | {r['condition']} | {r['open_fraction']:g} | "
                         + " | ".join(f"{v:.1f} m" for v in r["runout_m"]) + " |")
        return "\n".join(lines) + "\n"
    if name == "convergence-demo":
        return "```\n" + data["table"] + "\n\n" + "\n".join(data["maps"]) + "\n```\n"
    if name == "bench":
        lines = ["| model | nodes | steps | wall (s) | node-steps/s | bytes per release node |", "|---|---|---|---|---|---|"]
        lines += [f"| {r['model']} | {r['nodes']:,} | {r['steps']} | {r['wall_s']:.2f} | "
                  f"{r['node_steps_per_s'] / 1e6:.2f} M | {r['bytes_per_node']:,} |" for r in data["rows"]]
        return "\n".join(lines) + "\n"
    raise KeyError(name)


def _clogging_tables(data: dict) -> str:
    def drained(s):
        sc = s.get("screens") or []
        return " / ".join(f"{x['drained_volume_m3']:,.0f}" for x in sc) + " m³" if sc else "—"

    heads = [("no screens", "none", "—"), ("ideal screens (the demo's)", "ideal", "1")]
    heads += [(label, label, f"{f:g}") for label, f in CLOG_CONDITIONS]
    heads += [("mostly clogged, the layer's k_s = 1e-3 m/s", "open cake", f"{CLOG_CONDITIONS[-1][1]:g}")]
    lines = ["| screens | open fraction | passed at the checkpoint | runout along the path | drained, screen 1 / 2 |",
             "|---|---|---|---|---|"]
    lines += [f"| {label} | {f} | {_checkpoint(data[key])[0]} | {data[key]['runout']['runout_m']:,.0f} m | "
              f"{drained(data[key])} |" for label, key, f in heads]
    e = data["ensemble"]
    fs = ", ".join(f"{v:.2f}" for v in e["open_fraction"])
    lines += ["", f"Single screens at four stations, {len(e['open_fraction'])} members whose screens have open "
              f"fractions {fs} (uniform from {CLOG_RANGE[1]:g} to {CLOG_RANGE[2]:g}, the same for every placement):",
              "", "| placement | passed at the checkpoint, mean | members' min – max | margin, mean | worst member's "
              "margin |", "|---|---|---|---|---|"]
    for row in e["ranking"]:
        name = "no screen" if row["placement"] == "none" else row["placement"]
        margin = "—" if row["placement"] == "none" else f"{row['margin']:+,.0f} m³"
        worst = "—" if row["placement"] == "none" else f"{row['margin_worst']:+,.0f} m³"
        lines.append(f"| {name} | {_m3(row['volume_passed'])} | {row['objective_min']:,.0f} – "
                     f"{row['objective_max']:,.0f} m³ | {margin} | {worst} |")
    return "\n".join(lines) + "\n"


def provenance() -> dict:
    """The commit and the machine of a measurement."""
    def git(*args):
        p = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=False)
        return p.stdout.strip()

    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor()) if Path("/proc/cpuinfo").exists() else \
        platform.processor()
    dirty = bool(git("status", "--porcelain", "--", "debrisflow", "hazard", ":!hazard/docfigures.py"))
    from debrisflow import __version__

    return {"version": __version__, "commit": git("rev-parse", "--short=10", "HEAD") + ("+changes" if dirty else ""),
            "machine": f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores, {cpu}",
            "python": platform.python_version(), "date": git("log", "-1", "--format=%cs") or "",
            "load": round(os.getloadavg()[0], 1) if hasattr(os, "getloadavg") else None}


def slow_block(name: str, entry: dict) -> str:
    p = entry["provenance"]
    return (render_slow(name, entry["data"]) + f"\n<sub>Measured by `python -m hazard.docfigures --slow`: version "
            f"{p['version']}" + (f" ({p['date']})" if p.get("date") else "") + f", {p['machine']}, Python {p['python']}"
            + (f", load average {p['load']:g} as it ended" if p.get("load") is not None else "") + ".</sub>\n")


def load_slow() -> dict:
    return json.loads(SLOW_DATA.read_text()) if SLOW_DATA.exists() else {}


# ------------------------------------------------------------------------------------------------ writing
def write_blocks(figures: dict[str, str]) -> list[str]:
    """Put ``figures`` (name -> text) into the pages that hold their markers; returns the names changed."""
    changed = []
    for page in pages():
        text = page.read_text(encoding="utf-8")
        new = text
        for name in blocks(text):
            if name in figures:
                new = replace_block(new, name, figures[name])
        if new != text:
            page.write_text(new, encoding="utf-8")
            changed += [n for n in blocks(text) if n in figures and blocks(text)[n] != blocks(new)[n]]
    return changed


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m hazard.docfigures", description=__doc__.split("\n\n")[0])
    p.add_argument("--from", dest="source", metavar="DIR", help="a demo's output folder (default: run the demo)")
    p.add_argument("--slow", nargs="*", metavar="NAME", default=None,
                   help=f"also run the slow figures (all, or those named: {', '.join(SLOW)})")
    p.add_argument("--no-fast", action="store_true", help="leave the fast figures as they are")
    a = p.parse_args(argv)
    if a.no_fast:
        figures = {}
    elif a.source:
        figures = fast_figures(Path(a.source))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            figures = fast_figures(run_demo(Path(tmp) / "demo"))
    stored = load_slow()
    if a.slow is not None:
        for name in a.slow or list(SLOW):
            print(f"running {name} ...", flush=True)
            stored[name] = {"data": SLOW[name](), "provenance": provenance()}
            SLOW_DATA.write_text(json.dumps(stored, indent=1, ensure_ascii=False) + "\n")
    figures |= {name: slow_block(name, entry) for name, entry in stored.items()}
    changed = write_blocks(figures)
    print("updated: " + (", ".join(changed) if changed else "nothing (the pages were up to date)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
