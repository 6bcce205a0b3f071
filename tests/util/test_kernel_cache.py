"""An installed weldpath runs no stale kernel and finds the shipped ones (util/kernel_cache.py).

A fake installed package: a kernel compiled into its ``__pycache__`` and listed in the
manifest (what the wheel ships), plus a "leftover" compiled by a run of an earlier install.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numba
import pytest

from tests.util.modules import load_module
from weldpath.util.jit import kernels_cached
from weldpath.util.kernel_cache import MANIFEST, STAMP, prepare_kernel_cache

KERNEL = "from numba import njit\n\n@njit(cache=True)\ndef plus(x):\n    return x + 1\n"


_import = load_module


def _installed(folder: Path, key: str) -> tuple[Path, list[str]]:
    """A package ``folder`` whose kernel was compiled and shipped under manifest ``key``."""
    pkg = folder / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "kern.py").write_text(KERNEL)
    built = _import(pkg / "sub" / "kern.py", f"kc_{folder.name}_built")
    assert built.plus(41) == 42  # compiled into pkg/sub/__pycache__
    shipped = sorted(f.name for f in (pkg / "sub" / "__pycache__").iterdir() if ".nb" in f.name)
    assert shipped
    lines = [f"key {key}"] + [f"sub/__pycache__/{n}" for n in shipped]
    (pkg / MANIFEST).parent.mkdir(parents=True, exist_ok=True)
    (pkg / MANIFEST).write_text("\n".join(lines) + "\n")
    return pkg, shipped


def test_an_upgrade_removes_the_kernels_an_earlier_install_compiled(tmp_path: Path) -> None:
    pkg, shipped = _installed(tmp_path, "new")
    cache = pkg / "sub" / "__pycache__"
    stale = cache / "kern.other-9.py311.nbi"  # compiled by a run of the earlier install
    stale.write_bytes(b"old")
    (cache / STAMP).write_text("old")
    (cache / "kern.cpython-311.pyc").write_bytes(b"pyc")  # not a kernel: not ours to touch
    assert prepare_kernel_cache(pkg) == 0
    assert not stale.exists()
    assert sorted(f.name for f in cache.iterdir() if ".nb" in f.name) == shipped
    assert (cache / "kern.cpython-311.pyc").exists()
    assert (cache / STAMP).read_text() == "new"

    # a kernel this install's runs compile later is kept (the folder is stamped "new")
    later = cache / "kern.later-12.py311.nbi"
    later.write_bytes(b"new")
    from weldpath.util import kernel_cache

    kernel_cache._done.discard(pkg)  # a new process
    prepare_kernel_cache(pkg)
    assert later.exists()


def test_a_source_tree_without_a_manifest_is_left_alone(tmp_path: Path) -> None:
    pkg, _ = _installed(tmp_path, "k")
    (pkg / MANIFEST).unlink()
    compiled = pkg / "sub" / "__pycache__" / "kern.mine-3.py311.nbi"
    compiled.write_bytes(b"x")
    assert prepare_kernel_cache(pkg) == 0
    assert compiled.exists()
    assert not (pkg / "sub" / "__pycache__" / STAMP).exists()


def test_shipped_kernels_are_copied_to_numba_cache_dir_and_load_from_there(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With NUMBA_CACHE_DIR set Numba looks there, not in ``__pycache__`` where the wheel put
    the kernels: they are copied, and a fresh import loads them instead of compiling."""
    pkg, shipped = _installed(tmp_path / "a", "k")
    other = tmp_path / "b" / "pkg"  # the same install, seen fresh
    shutil.copytree(pkg, other)
    user = tmp_path / "numba-cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(user))
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(user))
    before = _import(other / "sub" / "kern.py", "kc_before")
    assert kernels_cached(before.plus) is False  # Numba looks in NUMBA_CACHE_DIR: empty
    assert prepare_kernel_cache(other) == len(shipped)
    assert prepare_kernel_cache(other) == 0  # once per process
    seeded = _import(other / "sub" / "kern.py", "kc_seeded")
    assert kernels_cached(seeded.plus) is True
    assert seeded.plus(1) == 2
    assert seeded.plus.stats.cache_hits  # loaded, not compiled
