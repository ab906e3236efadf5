"""``python -m debrisflow.fvref [--quick]``: print the finite-volume reference's verification table
(:mod:`debrisflow.fvref.cases`)."""

import argparse

from .cases import format_rows, verification_rows

p = argparse.ArgumentParser(prog="python -m debrisflow.fvref", description=__doc__.split("\n\n")[0])
p.add_argument("--quick", action="store_true", help="the two coarsest resolutions only")
args = p.parse_args()
print(format_rows(verification_rows(quick=args.quick)))
