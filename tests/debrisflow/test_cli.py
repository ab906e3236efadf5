"""The command line: the demo writes readable maps; verify writes its table; bad input exits with 2."""

import csv
import subprocess
import sys

import xarray as xr


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "debrisflow.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_demo_writes_maps(tmp_path):
    out = tmp_path / "out"
    p = _run("demo", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "maps written to" in p.stdout
    with xr.open_dataset(out / "demo_maps.nc") as ds:
        assert float(ds.max_flow_height.max()) > 1.0
        assert ds.max_impact_pressure.attrs["units"] == "kPa"


def test_verify_quick_writes_the_table(tmp_path):
    path = tmp_path / "v.csv"
    p = _run("verify", "--quick", "--cases", "bingham_arrest", "--csv", str(path))
    assert p.returncode == 0, p.stdout + p.stderr
    rows = list(csv.DictReader(path.open()))
    assert rows and all(r["passed"] == "True" for r in rows)


def test_unknown_case_is_bad_input(tmp_path):
    p = _run("verify", "--cases", "nonsense", "--csv", str(tmp_path / "x.csv"))
    assert p.returncode == 2
    assert "unknown case" in p.stderr
