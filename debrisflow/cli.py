"""The ``debrisflow`` command: ``demo``, ``verify``, ``bench``; ``fields``, which prints ``docs/fields.md``
(``python -m debrisflow.cli fields > docs/fields.md``); and ``laws``, which prints the basal laws' table
(``python -m debrisflow.cli laws --docs`` rewrites it in ``docs/model.md`` §4.1).

Exit codes: 0 done, 2 bad input (the message says what and how to fix it), 1 solver failure or a failed check.
"""

from __future__ import annotations

import argparse
import sys

from .errors import InputError, SolverError


def _verify(args) -> int:
    from . import verification as v

    cases = args.cases.split(",") if args.cases else None
    if cases:
        known = {**v.CASES, **v.KNOWN_FAILURES}
        unknown = [c for c in cases if c not in known]
        if unknown:
            raise InputError(f"unknown case(s) {unknown}; choose from {sorted(known)}")
    print("running the verification cases" + (" (cheapest resolution only)" if args.quick else "") + " ...",
          flush=True)
    rows = v.run_verification(quick=args.quick, cases=cases, csv_path=args.csv,
                              progress=lambda line: print(line, flush=True))
    print()
    print(v.format_table(rows))
    failed = [r for r in rows if not r.passed]
    print(f"\n{len(rows) - len(failed)} passed, {len(failed)} failed; table written to {args.csv}")
    return 1 if failed else 0


def _bench(args) -> int:
    from . import bench

    sizes = tuple(int(s) for s in args.sizes.split(","))
    steps = tuple(int(s) for s in args.steps.split(","))
    if len(steps) != len(sizes):
        raise InputError("--steps needs one count per --sizes entry")
    print("model      nodes  steps    wall_s node-steps/s  B/node", flush=True)
    rows = bench.run_bench(sizes=sizes, steps=steps, csv_path=args.csv, progress=print,
                           models=tuple(args.models.split(",")))
    print()
    print(bench.format_rows(rows))
    cost = {(r["model"], r["nodes"]): r["wall_s"] / (r["nodes"] * r["steps"]) for r in rows}
    for model in dict.fromkeys(r["model"] for r in rows):
        sizes = sorted(n for m, n in cost if m == model)
        if len(sizes) >= 2:
            print(f"\n{model}: cost per node-step at {sizes[-1]} / at {sizes[-2]} nodes: "
                  f"{cost[(model, sizes[-1])] / cost[(model, sizes[-2])]:.2f}")
    for n in sorted({n for m, n in cost if m == "1P"}):
        if ("1P+pwp", n) in cost:
            print(f"1P+pwp / 1P cost per node-step at {n} nodes: {cost[('1P+pwp', n)] / cost[('1P', n)]:.2f}")
    print(f"memory per release node with 20 column points: 1P+pwp {bench.bytes_per_release_node('1P+pwp', 20)} B, "
          f"2P+pwp {bench.bytes_per_release_node('2P+pwp', 20)} B (solid + fluid rows)")
    print(f"import + first step (fresh interpreter, warm cache): {bench.first_step_time():.2f} s")
    print(f"table written to {args.csv}")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="debrisflow", description="Depth-integrated SPH debris-flow toolkit")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="run the demo flow on the terrain shipped in data/")
    d.add_argument("--out", default="debrisflow-out", help="output folder (default: debrisflow-out)")
    v = sub.add_parser("verify", help="run the verification cases and print the speed-versus-error table")
    v.add_argument("--quick", action="store_true", help="cheapest resolution of each case only")
    v.add_argument("--cases", default="", help="comma-separated case names (default: all but the known failures, "
                   "stoker, which fails its 3 %% target at the default artificial viscosity and runs only when named)")
    v.add_argument("--csv", default="verification.csv", help="where to write the table")
    b = sub.add_parser("bench", help="throughput benchmark")
    b.add_argument("--sizes", default="10000,100000,1000000", help="node counts")
    b.add_argument("--steps", default="200,60,20", help="steps per size")
    b.add_argument("--csv", default="bench.csv", help="where to write the table")
    b.add_argument("--models", default="1P,1P+pwp,2P,2P+pwp", help="comma-separated model levels")
    sub.add_parser("fields", help="print the state layer's tables as Markdown (docs/fields.md)")
    laws = sub.add_parser("laws", help="print the basal laws' table as Markdown (docs/model.md §4.1)")
    laws.add_argument("--docs", action="store_true", help="rewrite the table in docs/model.md instead")
    args = p.parse_args(argv)
    try:
        if args.command == "laws":
            from pathlib import Path

            from .rheology import law_table, update_docs

            if not args.docs:
                print(law_table())
                return 0
            model = Path(__file__).resolve().parent.parent / "docs" / "model.md"
            print(f"{model}: {'updated' if update_docs(model) else 'already up to date'}")
            return 0
        if args.command == "fields":
            from .fields import markdown

            sys.stdout.write(markdown())
            return 0
        if args.command == "demo":
            from .demo import main as demo_main

            return demo_main(["--out", args.out])
        if args.command == "verify":
            return _verify(args)
        return _bench(args)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except SolverError as e:
        print(f"solver failure: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
