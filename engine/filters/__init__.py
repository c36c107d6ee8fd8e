"""The artistic filters. Importing this package registers every filter module in it.

A filter lives in one module of this package (GEGL's one-file operations are the model): its
parameters declared at the top through :func:`register`, one process function below.
"""

import importlib
import pkgutil

from .registry import FILTERS, FilterSpec, apply, get, register

for _module in pkgutil.iter_modules(__path__):
    if _module.name not in ("registry", "common"):
        importlib.import_module(f"{__name__}.{_module.name}")

__all__ = ["FILTERS", "FilterSpec", "apply", "get", "register"]
