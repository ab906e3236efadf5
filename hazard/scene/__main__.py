"""``python -m hazard.scene``: print the scene-key reference table; ``--docs`` rewrites docs/scenes.md's copy."""

import sys
from pathlib import Path

from .sections import reference_table, update_readme

if sys.argv[1:] in (["--docs"], ["--readme"]):
    doc = Path(__file__).resolve().parents[2] / "docs" / "scenes.md"
    print(f"{doc}: {'updated' if update_readme(doc) else 'already up to date'}")
else:
    print(reference_table())
