"""Submodules imported on first use: a package's ``__getattr__`` that imports ``package.name`` when ``name`` is
asked for, so that ``import hazard`` stays light (the core and the GIS stack take seconds to import)."""

import importlib


def submodules(package: str):
    """A module ``__getattr__`` for ``package`` that imports its submodule ``name`` on first access."""

    def __getattr__(name: str):
        try:
            return importlib.import_module(f".{name}", package)
        except ModuleNotFoundError as exc:
            if exc.name != f"{package}.{name}":
                raise
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None

    return __getattr__
