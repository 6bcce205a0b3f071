"""Build backend: setuptools, plus the Numba kernels of ``weldpath demo`` compiled into the wheel.

A first run used to spend most of its time compiling (issue 18 item 6: 46.9 s of a cold
``weldpath demo``, 41.7 s of it in ``numba:compile``). ``pip install .`` builds the wheel on
the machine it installs on, so the build can compile the kernels ahead of time for exactly this
CPU, Python and Numba: it runs ``warmup.py`` (``weldpath demo`` the way a car body is planned,
and the sequencers, in two processes) with ``NUMBA_CACHE_DIR`` pointing at a fresh folder and
puts the cache files (``*.nbi`` index, ``*.nbc`` code) into each package's
``__pycache__`` in the wheel, where Numba's in-tree locator looks for them. They are Numba's own
cache files, validated by it on load: its index holds a hash of the source file, the Numba
version and the CPU, so a wheel moved to another machine, Python or Numba simply compiles as
before. Nothing else in the wheel changes.

``WELDPATH_BUILD_KERNELS=0`` skips the step (a plain setuptools wheel). If the compile run
fails, the wheel is built without kernels and the build says so; it never fails the install.
The compiled files are kept in ``build/weldpath-kernels/`` keyed by a hash of the sources, so
building the same tree twice (``pip install .`` then ``pip install ".[test]"``) compiles once.
Editable installs and sdists are plain setuptools: a source tree compiles into its own
``__pycache__`` on first use, as before.
"""

from __future__ import annotations

import base64
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
import zipfile
from pathlib import Path
from typing import Any

from setuptools import build_meta as _st

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
PKG = SRC / "weldpath"
#: The manifest of the shipped kernels in the package root (weldpath.util.kernel_cache.MANIFEST).
MANIFEST = "util/_kernels.txt"
#: Where compiled kernels are kept between builds of the same sources (``build/`` is ignored).
STORE = ROOT / "build" / "weldpath-kernels"
#: Environment variable that turns the compile step off ("0").
SWITCH = "WELDPATH_BUILD_KERNELS"
#: What the build runs to compile the kernels (``warmup.py`` beside this file): the demo the
#: way a car body is planned, and the sequencing kernels in a second process beside it.
WARMUP = Path(__file__).resolve().parent / "warmup.py"
#: The dependencies the compile run imports (``--no-figures``: no matplotlib or plotly).
COMPILE_NEEDS = frozenset({"numpy", "scipy", "numba", "trimesh", "tqdm"})
#: A compile run that takes longer than this is abandoned (the wheel is built without it).
TIMEOUT_S = 1200

# setuptools' hooks that need nothing from here
get_requires_for_build_sdist = _st.get_requires_for_build_sdist
prepare_metadata_for_build_wheel = _st.prepare_metadata_for_build_wheel
build_sdist = _st.build_sdist
get_requires_for_build_editable = _st.get_requires_for_build_editable
prepare_metadata_for_build_editable = _st.prepare_metadata_for_build_editable
build_editable = _st.build_editable


def _enabled() -> bool:
    return os.environ.get(SWITCH, "1").strip().lower() not in ("0", "no", "false", "off")


def _say(msg: str) -> None:
    sys.stderr.write(f"weldpath build: {msg}\n")  # a build backend's report goes to stderr
    sys.stderr.flush()


def _runtime_requirements() -> list[str]:
    """What the compile run needs of the package's dependencies (``COMPILE_NEEDS``), with the
    package's own version bounds: the build environment installs them a second time, so only
    these (16 s from pip's cache instead of 30 s for all of them)."""
    with open(ROOT / "pyproject.toml", "rb") as f:
        deps = tomllib.load(f)["project"]["dependencies"]
    return [d for d in deps if re.split(r"[\s<>=!~\[;]", d, maxsplit=1)[0] in COMPILE_NEEDS]


def get_requires_for_build_wheel(config_settings: dict[str, Any] | None = None) -> list[str]:
    """setuptools' build requirements, plus the runtime ones when the kernels are compiled."""
    extra = _runtime_requirements() if _enabled() else []
    return list(_st.get_requires_for_build_wheel(config_settings)) + extra


def _source_key() -> str:
    """Hash of everything a compiled kernel depends on: sources, Python, Numba, this machine."""
    h = hashlib.sha256()
    for path in sorted(PKG.rglob("*.py")):
        h.update(str(path.relative_to(PKG)).encode())
        h.update(path.read_bytes())
    h.update(sys.version.encode())
    try:
        import numba  # only in the build environment

        h.update(numba.__version__.encode())
    except ImportError:
        pass
    h.update(os.uname().machine.encode() if hasattr(os, "uname") else b"")
    return h.hexdigest()[:20]


def _cache_subdir(package_dir: Path) -> str:
    """The folder Numba's ``NUMBA_CACHE_DIR`` locator gives the functions of ``package_dir``
    (Numba's own rule: the folder's name and a hash of its path)."""
    from numba.core.caching import _CacheLocator  # only in the build environment

    return str(_CacheLocator.get_suitable_cache_subpath(str(package_dir / "__init__.py")))


def _compile(cache_dir: Path) -> bool:
    """Run the compile jobs with ``cache_dir`` as Numba's cache; ``True`` when they succeeded.

    Two processes, for the 2 cores a build has at least: ``warmup.py --part sequencing``
    compiles the sequencers while ``--part plan`` builds the grid and plans legs; the plan waits
    for the first to finish before its first sequencing problem (``--after``), so no kernel is
    compiled, nor its cache index written, by both."""
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = str(cache_dir)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(SRC), env.get("PYTHONPATH", "")) if p)
    with tempfile.TemporaryDirectory(prefix="weldpath-build-") as tmp:
        env["WELDPATH_CACHE"] = str(Path(tmp) / "legs")
        flag = Path(tmp) / "sequencing-done"
        py = [sys.executable, str(WARMUP)]
        t0 = time.perf_counter()
        jobs: list[tuple[str, subprocess.Popen[bytes]]] = []
        try:
            seq_cmd = [*py, "--part", "sequencing"]
            jobs.append(("sequencing", _start(seq_cmd, env, tmp, "sequencing")))
            plan_cmd = [*py, "--part", "plan", "--out", str(Path(tmp) / "demo")]
            jobs.append(("plan", _start([*plan_cmd, "--after", str(flag)], env, tmp, "plan")))
            results = []
            for name, job in jobs:
                job.wait(timeout=max(1.0, TIMEOUT_S - (time.perf_counter() - t0)))
                out = (Path(tmp) / f"{name}.log").read_text(errors="replace")
                results.append((name, job.returncode, out))
                if name == "sequencing":
                    flag.write_text("")  # the plan may sequence now, whatever became of this
        except (OSError, subprocess.TimeoutExpired) as exc:
            for _, job in jobs:
                job.kill()
            _say(f"compiling the kernels failed ({exc}); the wheel has none, a first run compiles")
            return False
    for name, code, out in results:
        if code != 0:
            tail = "\n".join((out or "").strip().splitlines()[-5:])
            _say(f"compiling the kernels failed ({name}, exit {code}):\n{tail}")
            return False
    _say(f"compiled the kernels in {time.perf_counter() - t0:.0f} s")
    return True


def _start(cmd: list[str], env: dict[str, str], cwd: str, name: str) -> subprocess.Popen[bytes]:
    """Start ``cmd`` with its output in ``cwd/name.log`` (a pipe could fill and stall it)."""
    with open(Path(cwd) / f"{name}.log", "wb") as log:
        return subprocess.Popen(cmd, env=env, cwd=cwd, stdout=log, stderr=subprocess.STDOUT)


def _kernels() -> dict[str, bytes]:
    """Wheel path -> content of every compiled kernel file, compiled now or kept from before."""
    store = STORE / _source_key()
    if not (store / "done").exists():
        shutil.rmtree(store, ignore_errors=True)
        try:
            store.parent.mkdir(parents=True, exist_ok=True)
            fresh = Path(tempfile.mkdtemp(prefix="numba-", dir=store.parent))
        except OSError:  # a read-only tree: compile in a temporary folder, keep nothing
            fresh = Path(tempfile.mkdtemp(prefix="weldpath-numba-"))
        if not _compile(fresh):
            shutil.rmtree(fresh, ignore_errors=True)
            return {}
        (fresh / "done").write_text("")
        try:
            fresh.rename(store)
        except OSError:
            store = fresh
    files: dict[str, bytes] = {}
    for init in sorted(PKG.rglob("__init__.py")):
        package_dir = init.parent
        cached = store / _cache_subdir(package_dir)
        if not cached.is_dir():
            continue
        rel = package_dir.relative_to(SRC).as_posix()
        for f in sorted(cached.iterdir()):
            if f.suffix in (".nbi", ".nbc"):
                files[f"{rel}/__pycache__/{f.name}"] = f.read_bytes()
    return files


def _record_line(name: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def _add_to_wheel(wheel: Path, files: dict[str, bytes]) -> None:
    """Rewrite ``wheel`` with ``files`` added and its RECORD updated (PEP 376/427)."""
    tmp = wheel.with_suffix(".tmp")
    with zipfile.ZipFile(wheel) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        record_name = next(n for n in src.namelist() if n.endswith(".dist-info/RECORD"))
        record = src.read(record_name).decode().splitlines()
        for info in src.infolist():
            if info.filename != record_name:
                dst.writestr(info, src.read(info))
        for name, data in files.items():
            dst.writestr(name, data)
        lines = [ln for ln in record if ln and not ln.startswith(record_name + ",")]
        lines += [_record_line(n, d) for n, d in files.items()]
        lines.append(f"{record_name},,")
        dst.writestr(record_name, "\n".join(lines) + "\n")
    os.replace(tmp, wheel)


def build_wheel(
    wheel_directory: str,
    config_settings: dict[str, Any] | None = None,
    metadata_directory: str | None = None,
) -> str:
    """setuptools' wheel, with the compiled kernels of ``weldpath demo`` added."""
    name = _st.build_wheel(wheel_directory, config_settings, metadata_directory)
    files: dict[str, bytes] = {}
    if _enabled():
        files = _kernels()
        size = sum(len(d) for d in files.values()) / 2**20
        _say(f"{len(files)} compiled kernel files ({size:.1f} MiB) added to the wheel")
    else:
        _say(f"{SWITCH}=0: no compiled kernels in the wheel")
    # always a manifest: a run after an upgrade removes the kernels earlier installs compiled
    # (weldpath.util.kernel_cache)
    files[f"weldpath/{MANIFEST}"] = _manifest(files)
    _add_to_wheel(Path(wheel_directory) / name, files)
    return name


def _manifest(files: dict[str, bytes]) -> bytes:
    """``key <hash of the sources>``, then each shipped file relative to the package root."""
    lines = [f"key {_source_key()}"]
    lines += sorted(n.removeprefix("weldpath/") for n in files)
    return ("\n".join(lines) + "\n").encode()
