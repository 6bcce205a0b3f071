"""The compiled kernels an installed weldpath ships, and no stale ones from an earlier install.

``pip install .`` builds a wheel whose packages' ``__pycache__`` folders hold the demo's Numba
kernels, compiled for this machine (tools/build_backend/weldpath_build.py), and a manifest,
``util/_kernels.txt``: the hash of the sources they were compiled from and the files shipped.
:func:`prepare_kernel_cache` (run before any command's work) does two things with it:

* **No stale kernels.** Numba checks a cached kernel against its own source file only: a kernel
  whose file is unchanged while one it calls, in another file, changed is loaded as it was
  compiled (Numba's documented limit). pip leaves the kernels a run compiled in site-packages
  when it upgrades weldpath (they are not in its RECORD), so after an upgrade such a kernel would
  run old code. Every cache folder weldpath manages is stamped with the sources' hash; when the
  stamp differs from the manifest, every compiled file in it that the wheel did not ship is
  deleted (it recompiles on first use).
* **The shipped kernels where Numba looks.** When Numba caches elsewhere (``NUMBA_CACHE_DIR``
  set, or a read-only install, where it falls back to the user-wide cache), they are copied
  there; otherwise such a run would compile what the wheel holds.

A source tree (an editable install) has no manifest: nothing is done; see
docs/architecture.md for editing kernels there. Nothing here imports Numba unless it must
ask where Numba caches, so a command's start stays light.
"""

from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

#: The manifest in the package root: ``key <hash>`` then one shipped file per line, relative
#: to the package root (``local/__pycache__/grid_kernel._run-689.py311.nbi``).
MANIFEST = "util/_kernels.txt"
#: The stamp in each managed cache folder: the hash its compiled files belong to.
STAMP = ".weldpath-kernels"
SUFFIXES = (".nbi", ".nbc")

_done: set[Path] = set()


def read_manifest(pkg: Path) -> tuple[str, dict[str, set[str]]] | None:
    """(key, package folder relative to ``pkg`` -> shipped file names), or None without one."""
    try:
        lines = (pkg / MANIFEST).read_text(encoding="utf-8").splitlines()
    except OSError:
        return None
    if not lines or not lines[0].startswith("key "):
        return None
    shipped: dict[str, set[str]] = {}
    for line in lines[1:]:
        rel = line.strip()
        if rel:
            folder, sep, name = ("/" + rel).rpartition("/__pycache__/")
            if sep and name:
                shipped.setdefault(folder.lstrip("/") or ".", set()).add(name)
    return lines[0][4:].strip(), shipped


def _purge(folder: Path, key: str, keep: set[str]) -> int:
    """Delete compiled files in ``folder`` not in ``keep`` unless it is stamped ``key``; stamp
    it. Returns the number deleted."""
    stamp = folder / STAMP
    try:
        if stamp.read_text(encoding="utf-8").strip() == key:
            return 0
    except OSError:
        pass
    gone = 0
    for f in folder.iterdir():
        if f.suffix in SUFFIXES and f.name not in keep:
            f.unlink(missing_ok=True)
            gone += 1
    _write(stamp, key.encode())
    return gone


def _write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    os.replace(tmp, path)  # whole or not at all, for a process reading it now


def _probe() -> None:
    """A function whose only use is to ask Numba's locators where they would cache."""


def _numba_folder(source: Path) -> Path | None:
    """The folder Numba caches the functions of ``source`` in (its own order of locators)."""
    from numba.core import caching, config

    if getattr(config, "CACHE_LOCATOR_CLASSES", ""):  # the user's choice: not ours to guess
        return None
    names = ("CacheImpl", "_CacheImpl")  # (Numba before 0.68: with an underscore)
    impl: Any = next(getattr(caching, n) for n in names if hasattr(caching, n))
    for cls in impl._locator_classes:
        locator = cls.from_function(_probe, str(source))
        if locator is not None:
            return Path(locator.get_cache_path())
    return None


def prepare_kernel_cache(root: Path | None = None) -> int:
    """Purge stale compiled kernels and put the shipped ones where Numba looks (module doc) for
    the installed package ``root`` (default weldpath's). Once per process; returns the files
    copied; never raises (a failure only costs compile time)."""
    pkg = Path(root) if root is not None else Path(__file__).resolve().parents[1]
    if pkg in _done:
        return 0
    _done.add(pkg)
    try:
        manifest = read_manifest(pkg)
        if manifest is None:
            return 0
        key, shipped = manifest
        elsewhere = bool(os.environ.get("NUMBA_CACHE_DIR")) or not os.access(pkg, os.W_OK)
        copied = purged = 0
        for init in sorted(pkg.rglob("__init__.py")):
            folder = init.parent
            rel = folder.relative_to(pkg).as_posix()
            keep = shipped.get(rel, set())
            pycache = folder / "__pycache__"
            if pycache.is_dir() and os.access(pycache, os.W_OK):
                purged += _purge(pycache, key, keep)
            if not elsewhere or not keep:
                continue
            target = _numba_folder(init)
            if target is None or target.resolve() == pycache.resolve():
                continue
            purged += _purge(target, key, keep)
            for name in sorted(keep):
                dest = target / name
                if not dest.exists() and (pycache / name).exists():
                    _write(dest, (pycache / name).read_bytes())
                    copied += 1
        if purged or copied:
            log.info(
                "Numba's cache: %d compiled files of an earlier install removed, %d shipped "
                "files copied",
                purged,
                copied,
            )
        return copied
    except Exception as exc:  # (the file system, Numba's internals: compile instead)
        log.debug("cannot prepare Numba's cache: %s", exc)
        return 0
