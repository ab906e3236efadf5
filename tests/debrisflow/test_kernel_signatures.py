"""The kernels' signatures stay small (issue 10: state travels as the records of ``debrisflow.records``)."""

import importlib
import inspect
import pkgutil

import numba

import debrisflow
from debrisflow import records

MAX_PARAMETERS = 15


def _kernels():
    for info in pkgutil.iter_modules(debrisflow.__path__):
        module = importlib.import_module(f"debrisflow.{info.name}")
        for name, obj in vars(module).items():
            if isinstance(obj, numba.core.registry.CPUDispatcher) and obj.py_func.__module__ == module.__name__:
                yield f"{module.__name__}.{name}", obj.py_func


def test_no_kernel_takes_more_than_fifteen_parameters():
    kernels = dict(_kernels())
    # the loop and its passes are all found (a rename that hides them from this test would make it vacuous)
    for name in ("debrisflow.stepper.advance", "debrisflow.stepper.evaluate", "debrisflow.maps.accumulate",
                 "debrisflow.neighbours.fill_pairs", "debrisflow.sph.pressure_acceleration",
                 "debrisflow.porepressure.step_columns", "debrisflow.inflow.enter_rows"):
        assert name in kernels
    assert len(kernels) > 60
    wide = {name: len(inspect.signature(fn).parameters) for name, fn in kernels.items()
            if len(inspect.signature(fn).parameters) > MAX_PARAMETERS}
    assert wide == {}


def test_records_declare_their_fields_in_their_docstrings():
    """Every record field is named in its record's docstring (what it holds, with its unit)."""
    for name in records.__all__:
        record = getattr(records, name)
        if not isinstance(record, type):
            continue
        for field in record._fields:
            assert field in record.__doc__, (name, field)
