"""Test configuration shared by every test module."""

import os
import sys
from pathlib import Path

# GNU OpenMP threads spin between parallel regions; on a busy 2-core machine that makes numba's parallel
# kernels tens of times slower. Passive waiting costs nothing measurable when the machine is idle.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
sys.path.insert(0, str(Path(__file__).resolve().parent))


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def kot_demo(tmp_path_factory):
    """``debrisflow demo`` run once per test session, as a user runs it: (the finished process, its output
    folder). The demo's own tests and the check of the documents' figures (tests/hazard/test_docfigures.py) share it."""
    import hazard_scenes as hs

    out = tmp_path_factory.mktemp("kot-demo") / "demo"
    # it runs until the flow has practically stopped: about two minutes of CPU, far longer on a busy machine
    return hs.run_cli("demo", "--out", str(out), "--quiet", timeout=3600), out
