"""An ensemble's results as data: the scenario records as a Dataset (:func:`scenario_dataset`), the ranking of
the placements by an objective (:func:`rank`), the printed table (:func:`format_table`, the thesis's Table 5.2)
and a digest of the runs' notes."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence

import numpy as np
import xarray as xr

from .scenarios import BASELINE, COSTS, METRICS, number_or_nan


def scenario_dataset(records: Sequence[dict], parameters: Mapping[str, tuple] | None = None) -> xr.Dataset:
    """The scenario records as a Dataset with dim ``scenario`` (see :class:`EnsembleResult`)."""
    keys = [r["key"] for r in records]
    n_measures = [0 if r["combination"] == BASELINE else r["combination"].count("+") + 1 for r in records]
    n_dams = [len(r.get("dams") or []) for r in records]
    coords = {
        "scenario": ("scenario", keys, {"long_name": "scenario key: measures combination and member"}),
        "screens": ("scenario", [r["combination"] for r in records],
                    {"long_name": "candidate measures in place (screens and dams), joined by '+' ('none': "
                                  "baseline)"}),
        "n_measures": ("scenario", n_measures, {"long_name": "number of measures", "units": "1"}),
        "n_screens": ("scenario", [m - d for m, d in zip(n_measures, n_dams, strict=True)],
                      {"long_name": "number of screens", "units": "1"}),
        "n_dams": ("scenario", n_dams, {"long_name": "number of dams and walls", "units": "1"}),
        "dams": ("scenario", ["+".join(r.get("dams") or []) for r in records],
                 {"long_name": "the candidate dams among the measures, joined by '+'"}),
        "member": ("scenario", [int(r["member"]) for r in records], {"long_name": "ensemble member index"}),
        "scenario_hash": ("scenario", [r.get("scenario_hash", "") for r in records],
                          {"long_name": "sha256 of the scenario definition (base scene hash, screens, dams, "
                                        "parameters)"}),
        "scene_hash": ("scenario", [r.get("scene_hash", "") for r in records],
                       {"long_name": "hash of the scenario's scene (scene.hash())"}),
        "status": ("scenario", [r.get("status", "failed") for r in records], {"long_name": "ok or failed"}),
        "error": ("scenario", [r.get("error", "") for r in records], {"long_name": "error of a failed scenario"}),
        "notes": ("scenario", [" | ".join((r.get("summary") or {}).get("notes") or []) for r in records],
                  {"long_name": "what a reader of the scenario's maps must know (its summary's notes, joined "
                                "by ' | ')"}),
    }
    for name in sorted(parameters or {}):
        dist = (parameters or {})[name]
        coords[f"param_{name}"] = ("scenario", [float(r["parameters"].get(name, math.nan)) for r in records],
                                   {"long_name": f"sampled {name}", "distribution": json.dumps(list(dist))})
    data = {m: ("scenario", np.array([number_or_nan(r.get(m)) for r in records], dtype=np.float64),
                {"units": u, "long_name": ln}) for m, (u, ln) in METRICS.items()}
    return xr.Dataset(data, coords=coords, attrs={"title": "placement ensemble: metrics per scenario"})


def rank(ds: xr.Dataset, objective: str = "volume_passed") -> xr.Dataset:
    """Rank the placements (combinations of measures) by the mean of ``objective`` over their ok members.

    Returns a Dataset with dim ``placement`` (sorted: baseline first, then by number of measures, best first),
    the mean of every metric, ``members_ok``/``members_failed``, ``margin`` (baseline minus placement, in the
    objective's units: positive is better than the baseline), ``relative_margin`` (margin over the baseline)
    and ``rank`` (1 = best among placements with the same number of measures; 0 for the baseline; ties on the
    objective go to the shorter runout, then the smaller pressure area). Placements with no ok member get NaN
    metrics and rank -1.

    Across the members, so that a placement that works only in some (a screen that helps only while it is clean,
    under a clogging range) shows: ``objective_min``, ``objective_max``, ``objective_std`` (the members' spread,
    standard deviation with ddof 0) and ``margin_worst``, the smallest of the per-member margins (baseline member
    ``m`` minus the placement's member ``m``: the members share their samples, common random numbers).
    """
    combos = list(dict.fromkeys(ds["screens"].values.tolist()))
    ok = ds["status"].values == "ok"
    screens = ds["screens"].values
    n_dams = ds["n_dams"].values if "n_dams" in ds.coords else np.zeros(screens.size, dtype=int)
    dams = ds["dams"].values if "dams" in ds.coords else np.full(screens.size, "")
    rows = []
    for c in combos:
        sel = (screens == c) & ok
        first = int(np.flatnonzero(screens == c)[0])
        n = 0 if c == BASELINE else c.count("+") + 1
        row = {"placement": c, "n_measures": n, "n_screens": n - int(n_dams[first]), "n_dams": int(n_dams[first]),
               "dams": str(dams[first]),
               "members_ok": int(sel.sum()), "members_failed": int(((screens == c) & ~ok).sum())}
        for m in METRICS:
            # a cost is the placement's, whatever its members did
            v = ds[m].values[screens == c] if m in COSTS else ds[m].values[sel]
            v = v[np.isfinite(v)]
            row[m] = float(v.mean()) if v.size else math.nan
        v = ds[objective].values[sel]
        members = ds["member"].values[sel][np.isfinite(v)]
        v = v[np.isfinite(v)]
        row["by_member"] = dict(zip(members.tolist(), v.tolist(), strict=True))
        row["objective_min"], row["objective_max"], row["objective_std"] = (
            (float(v.min()), float(v.max()), float(v.std())) if v.size else (math.nan,) * 3)
        rows.append(row)
    base = next((r for r in rows if r["placement"] == BASELINE), None)
    b = base[objective] if base else math.nan
    for r in rows:
        r["margin"] = b - r[objective]
        r["relative_margin"] = r["margin"] / b if b and np.isfinite(b) and b != 0 else math.nan
        paired = [base["by_member"][m] - v for m, v in r["by_member"].items() if base and m in base["by_member"]]
        r["margin_worst"] = float(min(paired)) if paired else math.nan
    def order(r):
        # Ties on the objective (e.g. several pairs that let nothing pass) go to the shorter runout, then the
        # smaller area above the pressure threshold.
        v = r[objective]
        tie = tuple(r[m] if np.isfinite(r[m]) else math.inf for m in ("runout", "pressure_area"))
        return (r["n_measures"], 0 if np.isfinite(v) else 1, v if np.isfinite(v) else 0.0) + tie + (r["placement"],)
    rows.sort(key=order)
    for n in {r["n_measures"] for r in rows}:
        k = 1
        for r in rows:
            if r["n_measures"] != n:
                continue
            if r["placement"] == BASELINE:
                r["rank"] = 0
            elif np.isfinite(r[objective]):
                r["rank"] = k
                k += 1
            else:
                r["rank"] = -1
    data = {m: ("placement", [r[m] for r in rows], {"units": u, "long_name": f"mean over members: {ln}"})
            for m, (u, ln) in METRICS.items()}
    units = METRICS[objective][0]
    data["margin"] = ("placement", [r["margin"] for r in rows],
                      {"units": units, "long_name": f"baseline {objective} minus the placement's (positive: better)"})
    data["relative_margin"] = ("placement", [r["relative_margin"] for r in rows],
                               {"units": "1", "long_name": "margin over the baseline's value"})
    for key, what in (("min", "smallest"), ("max", "largest"), ("std", "standard deviation (ddof 0) of the")):
        data[f"objective_{key}"] = ("placement", [r[f"objective_{key}"] for r in rows],
                                    {"units": units, "long_name": f"{what} {objective} over the ok members"})
    data["margin_worst"] = ("placement", [r["margin_worst"] for r in rows],
                            {"units": units, "long_name": f"smallest per-member margin: baseline member m's "
                                                          f"{objective} minus the placement's member m's"})
    data["rank"] = ("placement", [r["rank"] for r in rows],
                    {"long_name": "rank among placements with as many measures (1 best, 0 baseline, -1 failed)"})
    return xr.Dataset(data, coords={
        "placement": ("placement", [r["placement"] for r in rows],
                      {"long_name": "combination of measures (screens and dams)"}),
        "n_measures": ("placement", [r["n_measures"] for r in rows], {"units": "1"}),
        "n_screens": ("placement", [r["n_screens"] for r in rows], {"units": "1"}),
        "n_dams": ("placement", [r["n_dams"] for r in rows], {"units": "1"}),
        "dams": ("placement", [r["dams"] for r in rows], {"long_name": "its dams, joined by '+'"}),
        "members_ok": ("placement", [r["members_ok"] for r in rows]),
        "members_failed": ("placement", [r["members_failed"] for r in rows]),
    }, attrs={"objective": objective, "objective_units": units})


def best(ranking: xr.Dataset, n_screens: int) -> str | None:
    """The best placement with ``n_screens`` measures (screens and dams; None if none ran)."""
    sel = (_n_measures(ranking) == n_screens) & (ranking["rank"].values == 1)
    return str(ranking["placement"].values[sel][0]) if sel.any() else None


def _n_measures(ranking: xr.Dataset) -> np.ndarray:
    """Measures per placement (a ranking written before dams counts screens only)."""
    return (ranking["n_measures"] if "n_measures" in ranking.coords else ranking["n_screens"]).values


def best_few(ranking: xr.Dataset, k: int, baseline: bool) -> list[str]:
    """The baseline and the ``k`` best placements overall (by the objective)."""
    obj = ranking.attrs["objective"]
    p = ranking["placement"].values
    v = ranking[obj].values
    cand = [(v[i], str(p[i])) for i in range(p.size) if p[i] != BASELINE and np.isfinite(v[i])]
    out = [BASELINE] if baseline else []
    return out + [c for _, c in sorted(cand)[:k]]


#: How the printed table names a group of placements with as many measures ("screen" becomes "measure" once
#: the ensemble has dams).
GROUP_LABELS = {1: ("single {}", "single {}s"), 2: ("pair", "pairs"), 3: ("triple", "triples")}


def _group_label(n: int, plural: bool, word: str = "screen") -> str:
    return GROUP_LABELS.get(n, ("{n} {}s", "{n} {}s"))[1 if plural else 0].format(word, n=n)


def _kind(n_screens: int, n_dams: int) -> str:
    """A placement's measures by kind: ``screen``, ``dam``, ``2 screens+dam`` ..."""
    parts = [(n_screens, "screen"), (n_dams, "dam")]
    text = "+".join(("" if n == 1 else f"{n} ") + w + ("" if n == 1 else "s") for n, w in parts if n)
    return text or "-"


def format_table(ranking: xr.Dataset, objective: str | None = None) -> str:
    """The ranking as text: the thesis's Table 5.2 (volume passed, ratio and speed at the checkpoint), the runout
    (the first tie-break), the objective's margin over the baseline, the placement's measures by kind and its
    costs (screens' area; with dams their total length and highest crest above the ground), and the best
    placement of each size.

    Ranks count within a group of placements with as many measures; each group has its heading line. A closing
    line states how ties on the objective are broken."""
    objective = objective or ranking.attrs.get("objective", "volume_passed")
    units = METRICS[objective][0]
    n_meas = _n_measures(ranking)
    n_dams = ranking["n_dams"].values if "n_dams" in ranking.coords else np.zeros(n_meas.size, dtype=int)
    with_dams = bool((n_dams > 0).any())
    word = "measure" if with_dams else "screen"
    has_costs = "screen_area" in ranking
    cost_head = ""
    if has_costs:
        cost_head = f"  {'kind':<14} {'screens m2':>10}" + (f" {'dams m':>7} {'crest m':>7}" if with_dams else "")
    # with several members, their spread: the objective's range and the worst per-member margin
    spread = bool((ranking["members_ok"].values > 1).any()) and "objective_min" in ranking
    spread_head = f" {'members min - max':>21} {'worst margin':>12}" if spread else ""
    head = (f"{'rank':>4}  {'measures' if with_dams else 'screens':<24} {'volume passed m3':>16} {'ratio':>7} "
            f"{'speed m/s':>9} {'runout m':>9} {objective + ' margin':>24}{spread_head}{cost_head}")
    lines = [head, "-" * len(head)]
    group = None
    for i in range(ranking.sizes["placement"]):
        r = {k: ranking[k].values[i] for k in ("volume_passed", "passed_ratio", "checkpoint_peak_speed", "runout",
                                               "margin", "relative_margin", "rank", "members_ok",
                                               "members_failed")}
        name = str(ranking["placement"].values[i])
        if name != BASELINE and int(n_meas[i]) != group:
            group = int(n_meas[i])
            count = int((n_meas == group).sum())
            lines.append(f"{_group_label(group, True, word)} ({count}), ranked among themselves:")
        rk = "base" if name == BASELINE else ("fail" if r["rank"] < 0 else str(int(r["rank"])))
        if name == BASELINE:
            margin = "-"
        elif np.isfinite(r["margin"]):
            rel = f" ({100 * r['relative_margin']:+.1f} %)" if np.isfinite(r["relative_margin"]) else ""
            margin = f"{_signed(r['margin'])} {units}{rel}"
        else:
            margin = "n/a"
        costs = ""
        if has_costs:
            nd = int(n_dams[i])
            costs = f"  {_kind(int(n_meas[i]) - nd, nd):<14} {_f(ranking['screen_area'].values[i], '10.0f')}"
            if with_dams:
                crest = ranking["dam_crest_height"].values[i]
                costs += (f" {_f(ranking['dam_length'].values[i], '7.0f')} "
                          + (_f(crest, "7.1f") if nd else f"{'-':>7}"))
        failed = f"  [{int(r['members_failed'])} failed]" if r["members_failed"] else ""
        spread_cols = ""
        if spread:
            lo, hi = ranking["objective_min"].values[i], ranking["objective_max"].values[i]
            worst = ranking["margin_worst"].values[i]
            rng = f"{_g(lo)} - {_g(hi)}" if np.isfinite(lo) else "n/a"
            spread_cols = f" {rng:>21} {'-' if name == BASELINE else (_signed(worst) if np.isfinite(worst) else 'n/a'):>12}"
        lines.append(f"{rk:>4}  {name:<24} {_f(r['volume_passed'], '16.1f')} {_f(r['passed_ratio'], '7.3f')} "
                     f"{_f(r['checkpoint_peak_speed'], '9.2f')} {_f(r['runout'], '9.1f')} {margin:>24}"
                     f"{spread_cols}{costs}{failed}")
    lines.append(f"ties on {objective} go to the shorter runout, then the smaller area above the pressure "
                 "threshold")
    if (ranking["members_ok"].values > 1).any():
        lines.append("values are means over each placement's ok members"
                     + (f"; min - max: {objective} over them; worst margin: the smallest of the per-member margins "
                        "(a placement that helps only in some members shows here)" if spread else ""))
    sizes = sorted({int(n) for n in n_meas if n > 0})
    for n in sizes:
        b = best(ranking, n)
        if b is not None:
            i = list(ranking["placement"].values).index(b)
            m, rel = ranking["margin"].values[i], ranking["relative_margin"].values[i]
            tail = f"{_signed(m)} {units}" + (f" ({100 * rel:+.1f} %)" if np.isfinite(rel) else "")
            kind = f" ({_kind(int(n_meas[i]) - int(n_dams[i]), int(n_dams[i]))})" if with_dams else ""
            lines.append(f"best {_group_label(n, False, word)}: {b}{kind}, {objective} {tail} against the baseline")
    return "\n".join(lines)


def _g(v: float) -> str:
    return f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.4g}"


def _signed(v: float) -> str:
    return f"{v:+,.0f}" if abs(v) >= 1000 else f"{v:+.4g}"


def _f(v, fmt: str) -> str:
    width = int(fmt.split(".")[0])
    return format(float(v), fmt) if np.isfinite(v) else "n/a".rjust(width)


def notes_digest(ds: xr.Dataset, shown: int = 3) -> list[str]:
    """One line per kind of note over the scenarios (a note's text up to its first ':'), with how many
    scenarios have it and which, so a condition such as "still moving at the end time" is never hidden by the
    ranking."""
    kinds: dict[str, list[str]] = {}
    for key, notes in zip(ds["scenario"].values, ds["notes"].values, strict=True):
        for note in filter(None, str(notes).split(" | ")):
            kind = note.split(":", 1)[0].strip()
            kinds.setdefault(kind, []).append(str(key))
    lines = []
    for kind, keys in kinds.items():
        more = f" and {len(keys) - shown} more" if len(keys) > shown else ""
        lines.append(f"{len(keys)} of {ds.sizes['scenario']} scenarios: {kind} ({', '.join(keys[:shown])}{more}; "
                     "see index.json)")
    return lines


__all__ = ["GROUP_LABELS", "best", "best_few", "format_table", "notes_digest", "rank", "scenario_dataset"]
