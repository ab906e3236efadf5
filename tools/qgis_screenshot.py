"""docs/qgis_kot.png: the Kot scene run from its layers in QGIS and classified into zones, all through the
plugin's Processing algorithms, and the layer group they open drawn as a page (maximum flow height, hazard
levels, legend) — in a headless QGIS, as the tests run it (tests/qgis_harness.py).

    PYTHONPATH=. python tools/qgis_screenshot.py [--node-spacing 6] [--end-time 600] [--out docs/qgis_kot.png]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import qgis_harness as qh  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--node-spacing", type=float, default=6.0)
    p.add_argument("--end-time", type=float, default=600.0)
    p.add_argument("--out", default=str(ROOT / "docs" / "qgis_kot.png"))
    args = p.parse_args(argv)
    if not qh.qgis_present():
        print(f"QGIS's Python bindings are not importable by {qh.QGIS_PYTHON}", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        plugins, command = qh.setup(tmp)
        out = tmp / "kot-from-layers"
        t0 = time.perf_counter()
        run = qh.drive(plugins, command, tmp, "debrisflow:run_layers",
                       qh.kot_layers_parameters(out, args.node_spacing, args.end_time, LOAD=False), timeout=3600)
        if "error" in run:
            print(run["error"], file=sys.stderr)
            return 1
        zones = qh.drive(plugins, command, tmp, "debrisflow:zones", {"RUN": str(out), "RETURN_PERIOD": 100},
                         layout=str(Path(args.out).resolve()),
                         title=f"Kot, run from its layers in QGIS ({args.node_spacing:g} m nodes, "
                               f"{args.end_time:g} s), and its zones")
        if "error" in zones:
            print(zones["error"], file=sys.stderr)
            return 1
        print(f"{args.out} written ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
