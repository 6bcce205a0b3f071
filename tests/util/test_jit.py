"""kernels_cached reads Numba's on-disk cache: no entry before the first call of a cached
kernel, an entry after it, and no answer (None) for what is not a cached kernel."""

from __future__ import annotations

import importlib.util
import shutil
import sys
from pathlib import Path
from typing import Any

import numba
import pytest

from weldpath.util.jit import kernels_cached, seed_kernel_cache


def _module(folder: Path, name: str, keep: bool = False, like: str | None = None) -> Any:
    """Import ``folder/name.py`` (written with a kernel ``twice`` unless ``keep``) under module
    name ``name``; ``like``: import the file ``like.py`` instead, as a new module."""
    path = folder / f"{like or name}.py"
    if not keep:
        path.write_text(
            "from numba import njit\n\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n"
        )
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_a_kernel_is_cached_once_it_has_run(tmp_path: Path) -> None:
    mod = _module(tmp_path, "weldpath_jit_probe")
    kernel = mod.twice
    assert kernels_cached(kernel) is False
    assert kernel(21) == 42  # compiled and written to the cache beside the module
    assert kernels_cached(kernel) is True
    fresh = _module(tmp_path, "weldpath_jit_probe")  # a new process would see the same file
    assert kernels_cached(fresh.twice) is True


def test_no_answer_for_what_is_not_a_cached_kernel() -> None:
    assert kernels_cached(len) is None


def test_shipped_kernels_are_seeded_into_numba_cache_dir(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With NUMBA_CACHE_DIR set, Numba looks there and not in the package's __pycache__, where
    the wheel ships the compiled kernels: seed_kernel_cache copies them, and a fresh import
    loads them instead of compiling."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    source = pkg / "seeded_kernel.py"
    source.write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef plus(x):\n    return x + 1\n"
    )
    built = _module(pkg, "seeded_kernel", keep=True)  # compiled into pkg/__pycache__
    assert built.plus(41) == 42
    shipped = sorted(f.name for f in (pkg / "__pycache__").glob("*.nb?"))
    assert shipped

    assert seed_kernel_cache(pkg) == 0  # Numba looks in __pycache__ itself: nothing to copy
    user = tmp_path / "numba-cache"
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(user))
    fresh = _module(pkg, "seeded_kernel_b", keep=True, like="seeded_kernel")
    assert kernels_cached(fresh.plus) is False
    other = tmp_path / "pkg2"
    shutil.copytree(pkg, other)
    assert seed_kernel_cache(other) == len(shipped)
    assert seed_kernel_cache(other) == 0  # once per folder
    seeded = _module(other, "seeded_kernel_c", keep=True, like="seeded_kernel")
    assert kernels_cached(seeded.plus) is True
    assert seeded.plus(1) == 2
    assert seeded.plus.stats.cache_hits
