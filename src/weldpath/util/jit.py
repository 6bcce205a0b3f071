"""What Numba's on-disk cache holds: whether a run will compile kernels first.

A run compiles the kernels it uses the first time (about a minute on 2 cores, BENCHMARKS.md
"First run"); later runs load them from the cache in a fraction of that. The CLI says so on a
terminal, so a silent minute is not taken for a hang. ``pip install .`` ships the demo's
kernels compiled in each package's ``__pycache__`` (tools/build_backend/weldpath_build.py);
:func:`seed_kernel_cache` copies them to where Numba looks instead, when that is elsewhere.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from numba import njit

log = logging.getLogger(__name__)

#: Numba's option that compiles a function without reference counting (``_nrt``).
NO_REFCOUNTS: dict[str, Any] = {"_nrt": False}
#: Decorator of the helpers of a kernel's inner loop that only read and write the arrays they
#: are given. Compiled with reference counting, such a helper increments and decrements the
#: count of every array it is passed, with atomic instructions, on every call, even once
#: inlined: on the biw map those calls took 30 % of the grid search's time, and most of the
#: escape flood's. ``forceinline`` lets LLVM inline it. What it calls is compiled the same way,
#: so it must allocate nothing, nor call anything that does (the compiler refuses: "Only accept
#: returning of array passed into the function as argument").
hot = njit(cache=True, forceinline=True, **NO_REFCOUNTS)


def kernels_cached(*dispatchers: Any) -> bool | None:
    """``True`` when the cache holds compiled code for every one of ``dispatchers`` (Numba
    ``@njit(cache=True)`` functions) for this Numba version and these sources, ``False`` when
    one has none, ``None`` when it cannot tell (a Numba without the cache internals read here:
    ``FunctionCache._cache_file._load_index``, an index whose source stamp must match)."""
    try:
        return all(bool(d._cache._cache_file._load_index()) for d in dispatchers)
    except Exception as exc:  # (internals of Numba: no answer rather than an error)
        log.debug("cannot read Numba's cache index: %s", exc)
        return None


_seeded: set[Path] = set()


def _probe() -> None:
    """A function whose only use is to ask Numba's locators where they would cache."""


def seed_kernel_cache(root: Path | None = None) -> int:
    """Copy the compiled kernels shipped in ``root``'s ``__pycache__`` folders (default the
    installed weldpath package) to the folder Numba caches that package's functions in, when
    that is another folder: ``NUMBA_CACHE_DIR`` when set, or the user-wide cache when the
    package's own folder is read-only (a system or container install). Without this such a
    run would compile what the wheel already holds. Files already there are left alone; Numba
    validates every file it loads (source hash, Numba version, CPU). Returns the number of files
    copied; once per folder and process; never raises (a failure only costs compile time)."""
    pkg = Path(root) if root is not None else Path(__file__).resolve().parents[1]
    if pkg in _seeded:
        return 0
    _seeded.add(pkg)
    try:
        from numba.core import caching, config

        if getattr(config, "CACHE_LOCATOR_CLASSES", ""):  # the user's choice: not ours to guess
            return 0
        names = ("CacheImpl", "_CacheImpl")  # (Numba before 0.68: with an underscore)
        impl: Any = next(getattr(caching, n) for n in names if hasattr(caching, n))
        copied = 0
        for shipped in sorted(pkg.rglob("__pycache__")):
            files = [f for f in shipped.iterdir() if f.suffix in (".nbi", ".nbc")]
            source = next(iter(sorted(shipped.parent.glob("*.py"))), None)
            if not files or source is None:
                continue
            for cls in impl._locator_classes:  # Numba's own order of choice
                locator = cls.from_function(_probe, str(source))
                if locator is not None:
                    break
            else:
                continue
            target = Path(locator.get_cache_path())
            if target.resolve() == shipped.resolve():
                continue
            for f in files:
                dest = target / f.name
                if dest.exists():
                    continue
                fd, tmp = tempfile.mkstemp(dir=target, prefix=".seed-")
                os.close(fd)
                shutil.copyfile(f, tmp)
                os.replace(tmp, dest)  # whole or not at all, for a process loading it now
                copied += 1
        if copied:
            log.info("copied %d compiled kernel files to Numba's cache", copied)
        return copied
    except Exception as exc:  # (internals of Numba, the file system: compile instead)
        log.debug("cannot seed Numba's cache with the shipped kernels: %s", exc)
        return 0
