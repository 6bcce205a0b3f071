"""Import a Python file as a module of a given name (test modules with Numba kernels in them,
and the build backend, which is not a package)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from typing import Any


def load_module(path: Path, name: str) -> Any:
    """Execute ``path`` as module ``name`` (registered in ``sys.modules``: Numba's cache needs
    the module to find its functions) and return it."""
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
