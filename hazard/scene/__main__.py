"""``python -m hazard.scene``: print the scene-key reference table; ``--readme`` rewrites README.md's copy."""

import sys
from pathlib import Path

from .sections import reference_table, update_readme

if sys.argv[1:] == ["--readme"]:
    readme = Path(__file__).resolve().parents[2] / "README.md"
    print(f"{readme}: {'updated' if update_readme(readme) else 'already up to date'}")
else:
    print(reference_table())
