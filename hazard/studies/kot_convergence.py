"""The Kot convergence study of issue 9: the shipped Kot scene as AvaFrame's com1DFA Kot case runs it — a dry
Coulomb flow (μ = 0.4, one phase), the same release, run to rest — at the node spacings 2.25, 3.18 and 4.5 m,
compared by :func:`hazard.studies.convergence.run_convergence` (docs/model.md §9.1).

Targets (issue 9, item 5), between the two finest levels: the area above 0.1 m changes by at most
:data:`AREA_TARGET_PERCENT` and the runout angle by at most :data:`ANGLE_TARGET_DEG`. :func:`targets` says whether
they hold; they are reported, not tuned for.

``python -m hazard.studies.kot_convergence [--out DIR] [--finest M]`` runs it (a few minutes on two cores) and prints
the table and the verdict; ``tests/hazard/test_kot_convergence.py`` (marked ``slow``) runs it as a test.
"""

from __future__ import annotations

import argparse
import math
import sys

#: Coulomb friction coefficient of AvaFrame's Kot case.
MU = 0.4
#: The finest node spacing (m): about 3,470 release nodes, AvaFrame's particle count on this case.
FINEST = 2.25
#: Simulated time (s) the runs may take to come to rest.
END_TIME = 600.0
#: Targets between the two finest levels.
AREA_TARGET_PERCENT = 5.0
ANGLE_TARGET_DEG = 0.3


def coulomb_scene(finest: float = FINEST):
    """The shipped Kot scene (``hazard/data/kot/scene.toml``) as a dry 1P Coulomb flow, μ = 0.4, without erosion,
    screens or pore pressure, run until every node is at rest (at most :data:`END_TIME`; not by the demo's
    kinetic-energy stop)."""
    from ..scene.demo import scene_path
    from ..scene.scene import Scene

    scene = Scene.from_toml(scene_path())
    return scene.replace(title="Kot, Coulomb mu = 0.4, 1P, to rest (issue 9 convergence study)",
                         screens=None, erosion=None, pore_pressure=None, release_pore_pressure_ratio=0.0,
                         material_law="coulomb", friction_angle=math.degrees(math.atan(MU)),
                         material_turbulence=None, material_porosity=None, run_model="1P",
                         run_end_time=END_TIME, run_stop_at_rest=True, run_kinetic_energy_fraction=0.0,
                         run_node_spacing=float(finest),
                         output_snapshot_times=[])


def targets(record: dict) -> dict:
    """The targets between the two finest levels of a study record (``convergence.json``): each with its
    measured change, its limit and whether it holds."""
    area = record["quantities"]["area_above_0.1m_m2"]["changes"][0]
    angle = record["quantities"]["runout_angle_deg"]["changes"][0]
    area_pct = area["change_percent"]
    angle_deg = angle["change"]
    return {
        "area_above_0.1m_change_percent": {
            "value": area_pct, "limit": AREA_TARGET_PERCENT,
            "holds": area_pct is not None and abs(area_pct) <= AREA_TARGET_PERCENT},
        "runout_angle_change_deg": {
            "value": angle_deg, "limit": ANGLE_TARGET_DEG,
            "holds": angle_deg is not None and abs(angle_deg) <= ANGLE_TARGET_DEG},
    }


def verdict_lines(record: dict) -> list[str]:
    """The targets as printed lines."""
    lines = []
    fine = record["levels"][0]["spacing_m"]
    coarse = record["levels"][1]["spacing_m"]
    for name, t in targets(record).items():
        value = "n/a" if t["value"] is None else f"{t['value']:+.2f}"
        unit = " %" if name.endswith("percent") else "°"
        lines.append(f"  target {name} ({coarse:.2f} -> {fine:.2f} m): {value}{unit}, limit ±{t['limit']:g}{unit}: "
                     + ("holds" if t["holds"] else "FAILS"))
    return lines


def main(argv=None) -> int:
    """Run the study; exit 0 when both targets hold, 1 when one fails."""
    p = argparse.ArgumentParser(prog="python -m hazard.studies.kot_convergence", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="kot-convergence", help="output folder (default: kot-convergence)")
    p.add_argument("--finest", type=float, default=FINEST, help="finest node spacing, m")
    p.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: the cores)")
    args = p.parse_args(argv)
    from .convergence import map_lines, run_convergence

    res = run_convergence(coulomb_scene(args.finest), args.out, levels=3, n_workers=args.workers)
    print(res.table())
    print()
    for line in map_lines(res.maps):
        print(line)
    for line in verdict_lines(res.record):
        print(line)
    print(f"written to {res.out_dir}")
    return 0 if all(t["holds"] for t in targets(res.record).values()) else 1


if __name__ == "__main__":
    sys.exit(main())
