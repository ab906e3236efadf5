"""Test configuration shared by every test module."""

import os
import sys
from pathlib import Path

# GNU OpenMP threads spin between parallel regions; on a busy 2-core machine that makes numba's parallel
# kernels tens of times slower. Passive waiting costs nothing measurable when the machine is idle.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
sys.path.insert(0, str(Path(__file__).resolve().parent))
