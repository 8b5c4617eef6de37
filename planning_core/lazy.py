"""Package faces that import their names on first use (PEP 562).

A package ``__init__`` lists which submodule defines each public name and sets
``__getattr__ = lazy_names(__name__, where)``: ``from planning_core.cell import Cell`` still
works, but importing one light submodule (the cell's pydantic configuration in the API, say)
no longer loads the geometry stack the other submodules need.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import Any


def lazy_names(package: str, where: dict[str, str]) -> Callable[[str], Any]:
    """The module ``__getattr__`` of ``package``: ``where`` maps a name to its module."""

    def getattr_(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)  # later lookups skip this function
        return value

    return getattr_
