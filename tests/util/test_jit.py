"""kernels_cached reads Numba's on-disk cache: no entry before the first call of a cached
kernel, an entry after it, and no answer (None) for what is not a cached kernel."""

from __future__ import annotations

from pathlib import Path

from tests.util.modules import load_module
from weldpath.util.jit import kernels_cached


def _module(folder: Path, name: str) -> object:
    path = folder / f"{name}.py"
    path.write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n"
    )
    return load_module(path, name)


def test_a_kernel_is_cached_once_it_has_run(tmp_path: Path) -> None:
    mod = _module(tmp_path, "weldpath_jit_probe")
    kernel = mod.twice  # type: ignore[attr-defined]
    assert kernels_cached(kernel) is False
    assert kernel(21) == 42  # compiled and written to the cache beside the module
    assert kernels_cached(kernel) is True
    fresh = _module(tmp_path, "weldpath_jit_probe")  # a new process would see the same file
    assert kernels_cached(fresh.twice) is True  # type: ignore[attr-defined]


def test_no_answer_for_what_is_not_a_cached_kernel() -> None:
    assert kernels_cached(len) is None
