"""The leg cache cannot lie: tampered entries are dropped and re-planned, corrupt files are
ignored with a warning and rebuilt, and the file is written atomically."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tests.trust.conftest import Cli, plan_args

from weldpath.legs.cache import LegCache


def _plan(cli: Cli, scene, cache: Path, out: Path) -> tuple[int, str, str]:
    return cli(*plan_args(scene, out, "--set", f"legs.cache_dir={str(cache)!r}", "--json"))


def _cache_file(cache: Path) -> Path:
    (path,) = cache.glob("*.npz")
    return path


def test_cache_rewritten_through_the_metal_is_not_used(
    cli: Cli, scene_dir, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    cache = tmp_path / "cache"
    assert _plan(cli, scene_dir, cache, tmp_path / "a")[0] == 0
    path = _cache_file(cache)
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    # every leg becomes a polyline through the plate (z = 0 is inside it), lengths true
    wps, offs = [], [0]
    for a, b in zip(data["a"], data["b"]):
        mid = (a + b) / 2
        mid[2] = 0.0
        wps.append(np.stack([a, mid, b]))
        offs.append(offs[-1] + 3)
    data["waypoints"] = np.concatenate(wps)
    data["offsets"] = np.array(offs, dtype=np.int64)
    data["length"] = np.array([np.linalg.norm(np.diff(w, axis=0), axis=1).sum() for w in wps])
    data["source"] = np.array(["planner"] * len(wps), dtype="U8")
    with open(path, "wb") as fh:
        np.savez(fh, **data)
    with caplog.at_level(logging.WARNING):
        code, _, _ = _plan(cli, scene_dir, cache, tmp_path / "b")
    assert code == 0 and "dropping a leg" in caplog.text
    code, out, _ = cli("check", tmp_path / "b" / "plan.json")
    assert code == 0, out
    # and the cache was repaired: a third run finds every leg acceptable
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        assert _plan(cli, scene_dir, cache, tmp_path / "c")[0] == 0
    assert "dropping" not in caplog.text


@pytest.mark.parametrize("damage", ["truncate", "empty", "garbage"])
def test_corrupt_cache_file_is_ignored_and_rebuilt(
    cli: Cli, scene_dir, tmp_path: Path, caplog: pytest.LogCaptureFixture, damage: str
) -> None:
    cache = tmp_path / "cache"
    assert _plan(cli, scene_dir, cache, tmp_path / "a")[0] == 0
    path = _cache_file(cache)
    raw = path.read_bytes()
    path.write_bytes(
        {"truncate": raw[: len(raw) // 2], "empty": b"", "garbage": b"\x00\xff" * 100}[damage]
    )
    for run in ("b", "c"):
        caplog.clear()
        with caplog.at_level(logging.WARNING):
            code, _, err = _plan(cli, scene_dir, cache, tmp_path / run)
        assert code == 0 and "Traceback" not in err
        assert ("ignoring unreadable leg cache" in caplog.text) == (run == "b")
    assert len(LegCache.open(cache, path.stem).legs) > 0


def test_cache_is_written_atomically(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from weldpath.legs.matrix import PlannedLeg

    cache = LegCache(tmp_path / "ctx.npz", {})
    a, b = np.zeros(3), np.ones(3)
    cache.add([(a, b, PlannedLeg(float(np.sqrt(3)), np.stack([a, b]), "straight"))])
    cache.save()
    good = (tmp_path / "ctx.npz").read_bytes()

    def boom(*args: object, **kw: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(KeyboardInterrupt):
        cache.save()
    assert (tmp_path / "ctx.npz").read_bytes() == good
    assert [p.name for p in tmp_path.iterdir()] == ["ctx.npz"]


def test_legs_planned_before_ctrl_c_are_cached(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C in the legs stage keeps what was planned: the legs finished before it are in the
    cache, exactly those (what the SIGINT test's rerun then reads)."""
    import dataclasses

    from tests.pipeline.scenes import quick_legs, write_clamp_scene

    import weldpath.legs.planning as planning
    from weldpath.pipeline import run_stages
    from weldpath.pipeline.config import PlanParams

    scene = write_clamp_scene(tmp_path / "scene")
    real = planning._run

    def interrupted(*args: Any, **kw: Any) -> Iterator[Any]:
        for k, leg in enumerate(real(*args, **kw)):
            if k == 5:
                raise KeyboardInterrupt
            yield leg

    monkeypatch.setattr(planning, "_run", interrupted)
    legs = quick_legs(mode="all", cache=True, cache_dir=str(tmp_path / "cache"))
    p = dataclasses.replace(PlanParams(sequencer="ils"), legs=legs)
    with pytest.raises(KeyboardInterrupt):
        run_stages(scene.workpiece, scene.joints, p)
    (path,) = (tmp_path / "cache").glob("*.npz")
    assert len(LegCache.open(tmp_path / "cache", path.stem).legs) == 5
