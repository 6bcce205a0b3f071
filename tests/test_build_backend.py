"""The build backend (tools/build_backend/weldpath_build.py) ships compiled kernels in the wheel.

What it relies on is tested here without building a wheel (CI builds one and checks that the
demo after it compiles nothing, .ci/run): that Numba's cache files written under
``NUMBA_CACHE_DIR`` are found where the backend looks for them and load from a package's
``__pycache__`` in a new import; that the rewritten wheel's RECORD matches its files; and that a
failed compile or the switch turned off still gives a plain wheel.
"""

from __future__ import annotations

import base64
import hashlib
import shutil
import zipfile
from pathlib import Path
from types import ModuleType

import numba
import pytest

from tests.util.modules import load_module
from weldpath.util.jit import kernels_cached

ROOT = Path(__file__).resolve().parents[1]


def _backend() -> ModuleType:
    return load_module(ROOT / "tools" / "build_backend" / "weldpath_build.py", "weldpath_build_t")


_load = load_module


def test_kernels_compiled_under_numba_cache_dir_load_from_the_packages_pycache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The backend's premise: compile with NUMBA_CACHE_DIR, copy the files into
    ``__pycache__`` beside the source, and a fresh import finds them without compiling."""
    wb = _backend()
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    source = pkg / "probe_kernel.py"
    source.write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef thrice(x):\n    return 3 * x\n"
    )
    store = tmp_path / "store"
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(store))
    built = _load(source, "weldpath_build_probe_a")
    assert built.thrice(14) == 42
    compiled = store / wb._cache_subdir(pkg)
    names = sorted(f.name for f in compiled.iterdir())
    assert any(n.endswith(".nbi") for n in names) and any(n.endswith(".nbc") for n in names)

    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    fresh = _load(source, "weldpath_build_probe_b")
    assert kernels_cached(fresh.thrice) is False  # nothing in __pycache__ yet
    (pkg / "__pycache__").mkdir(exist_ok=True)
    for f in compiled.iterdir():
        shutil.copy(f, pkg / "__pycache__" / f.name)
    shipped = _load(source, "weldpath_build_probe_c")
    assert kernels_cached(shipped.thrice) is True
    assert shipped.thrice(5) == 15
    assert shipped.thrice.stats.cache_hits  # loaded, not compiled


def _fake_wheel(folder: Path) -> Path:
    wheel = folder / "demo-0.1-py3-none-any.whl"
    files = {"demo/__init__.py": b"x = 1\n", "demo-0.1.dist-info/METADATA": b"Name: demo\n"}
    with zipfile.ZipFile(wheel, "w") as z:
        record = []
        for name, data in files.items():
            z.writestr(name, data)
            digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=")
            record.append(f"{name},sha256={digest.decode()},{len(data)}")
        record.append("demo-0.1.dist-info/RECORD,,")
        z.writestr("demo-0.1.dist-info/RECORD", "\n".join(record) + "\n")
    return wheel


def test_the_rewritten_wheel_records_every_file_it_holds(tmp_path: Path) -> None:
    wb = _backend()
    wheel = _fake_wheel(tmp_path)
    added = {
        "demo/__pycache__/k-3.py311.nbi": b"\x00index",
        "demo/__pycache__/k-3.py311.1.nbc": b"code",
    }
    wb._add_to_wheel(wheel, added)
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        record = z.read("demo-0.1.dist-info/RECORD").decode().splitlines()
        rows = {ln.split(",")[0]: ln.split(",")[1:] for ln in record if ln}
        assert names == set(rows)
        for name, (hash_, size) in rows.items():
            if name.endswith("RECORD"):
                assert hash_ == size == ""
                continue
            data = z.read(name)
            digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=")
            assert hash_ == "sha256=" + digest.decode() and int(size) == len(data)
        assert z.read("demo/__pycache__/k-3.py311.1.nbc") == b"code"
        assert z.read("demo/__init__.py") == b"x = 1\n"


def test_a_failed_compile_or_the_switch_off_gives_a_plain_wheel(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    wb = _backend()
    wheel = _fake_wheel(tmp_path)
    before = wheel.read_bytes()
    monkeypatch.setattr(wb._st, "build_wheel", lambda *a, **k: wheel.name)
    compiles: list[Path] = []

    def failing(cache_dir: Path) -> bool:
        compiles.append(cache_dir)
        return False

    monkeypatch.setattr(wb, "_compile", failing)
    monkeypatch.setattr(wb, "STORE", tmp_path / "store")
    original = tmp_path / "original.whl"
    original.write_bytes(before)

    def only_the_manifest() -> None:
        with zipfile.ZipFile(wheel) as z, zipfile.ZipFile(original) as o:
            assert set(z.namelist()) - set(o.namelist()) == {f"weldpath/{wb.MANIFEST}"}
            manifest = z.read(f"weldpath/{wb.MANIFEST}").decode().splitlines()
            assert len(manifest) == 1 and manifest[0].startswith("key ")  # no kernel listed
        wheel.write_bytes(before)

    assert wb.build_wheel(str(tmp_path)) == wheel.name
    assert len(compiles) == 1
    only_the_manifest()
    assert not any((tmp_path / "store").rglob("*"))  # nothing kept of a failed compile

    monkeypatch.setattr(wb._st, "get_requires_for_build_wheel", lambda *a: ["wheel"])
    monkeypatch.setenv(wb.SWITCH, "0")
    assert wb.build_wheel(str(tmp_path)) == wheel.name
    assert len(compiles) == 1  # not compiled again
    only_the_manifest()
    assert wb.get_requires_for_build_wheel() == ["wheel"]
    monkeypatch.delenv(wb.SWITCH)
    needs = wb.get_requires_for_build_wheel()
    assert needs[0] == "wheel" and any(r.startswith("numba>=") for r in needs[1:])
    assert not any(r.startswith(("matplotlib", "plotly")) for r in needs)  # not for --no-figures


def test_the_manifest_lists_the_shipped_files_as_the_runtime_reads_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from weldpath.util.kernel_cache import MANIFEST, read_manifest

    wb = _backend()
    assert wb.MANIFEST == MANIFEST
    files = {
        "weldpath/local/__pycache__/grid_kernel._run-689.py311.nbi": b"i",
        "weldpath/local/__pycache__/grid_kernel._run-689.py311.1.nbc": b"c",
        "weldpath/__pycache__/top.k-1.py311.nbi": b"i",
    }
    (tmp_path / MANIFEST).parent.mkdir(parents=True, exist_ok=True)
    (tmp_path / MANIFEST).write_bytes(wb._manifest(files))
    manifest = read_manifest(tmp_path)
    assert manifest is not None
    key, shipped = manifest
    assert key == wb._source_key()
    assert shipped == {
        "local": {"grid_kernel._run-689.py311.nbi", "grid_kernel._run-689.py311.1.nbc"},
        ".": {"top.k-1.py311.nbi"},
    }
