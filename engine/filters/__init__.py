"""The artistic filters. Importing this package registers every filter module in it.

A filter lives in one module of this package (GEGL's one-file operations are the model): its
parameters declared at the top through :func:`register`, one process function below.
"""

import importlib
import os

from .registry import FILTERS, FilterSpec, apply, get, register

# The package's own .py files, not pkgutil.iter_modules: that also lists __pycache__ to see whether it is a package,
# which costs a render more than importing the filters once the cache holds many Pythons' bytecode.
for _file in sorted(os.listdir(__path__[0])):
    if _file.endswith(".py") and _file not in ("__init__.py", "registry.py"):
        importlib.import_module(f"{__name__}.{_file[:-3]}")

__all__ = ["FILTERS", "FilterSpec", "apply", "get", "register"]
