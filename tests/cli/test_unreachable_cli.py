"""``--skip-unreachable`` on ``weldpath plan``/``demo``, and ``weldpath check`` on such plans
(in-process CLI calls: ``main([...])`` with the output captured)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tests.pipeline.scenes import SEALED_JOINTS, SEALED_REASONS, ClampScene, write_sealed_scene

from weldpath.cli.main import main

SKIPPED = [jid for jid, _, _ in SEALED_JOINTS if jid in SEALED_REASONS]


@pytest.fixture
def sealed(tmp_path: Path) -> ClampScene:
    return write_sealed_scene(tmp_path / "scene")


def plan_args(s: ClampScene, out: Path, *extra: str) -> list[str]:
    return [
        "plan",
        "--mesh",
        str(s.meshes[0]),
        "--mesh",
        str(s.meshes[1]),
        "--joints",
        str(s.joints_file),
        "--max-snap",
        "2",
        "--out",
        str(out),
        "--no-cache",
        "--workers",
        "1",
        "--no-progress",
        *extra,
    ]


def test_plan_without_the_flag_exits_2_listing_all(
    sealed: ClampScene, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(plan_args(sealed, tmp_path / "out"))
    err = capsys.readouterr().err
    assert rc == 2
    assert "3 joints cannot be reached" in err
    for jid in SKIPPED:
        assert f"joint {jid}: {SEALED_REASONS[jid]}" in err
    assert "--skip-unreachable" in err and "Traceback" not in err
    assert not (tmp_path / "out" / "plan.json").exists()


def test_many_unreachable_joints_are_capped_at_20_with_a_count(
    sealed: ClampScene, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rows = ["id,x,y,z,nx,ny,nz", "a,-30,0,2,0,0,1", "b,30,0,2,0,0,1"]
    rows += [
        f"s{k:02d},{100 + dx},{dy},0,,,"
        for k, (dx, dy) in enumerate(
            (dx, dy) for dx in (-10, -5, 0, 5, 10) for dy in (-10, -5, 0, 5, 10)
        )
    ]
    joints = tmp_path / "many.csv"
    joints.write_text("\n".join(rows) + "\n")
    args = plan_args(sealed, tmp_path / "out")
    args[args.index("--joints") + 1] = str(joints)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "25 joints cannot be reached" in err and "inside a sealed space: 25" in err
    assert "joint s19: inside a sealed space" in err and "s20" not in err
    assert "... and 5 more" in err


def test_skip_unreachable_plans_the_rest_and_check_passes(
    sealed: ClampScene, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(plan_args(sealed, out, "--skip-unreachable")) == 0
    text = capsys.readouterr().out
    assert "unreachable  3 joints skipped, not welded: b1 (inside a sealed space)" in text
    data = json.loads((out / "plan.json").read_text())
    assert [u["id"] for u in data["unreachable"]] == SKIPPED
    assert not set(SKIPPED) & set(data["sequence"])
    html = (out / "plan.html").read_text()
    assert "unreachable joints (3, not welded)" in html and "b2: unreachable" in html

    assert main(["check", str(out / "plan.json")]) == 0
    text = capsys.readouterr().out
    assert "OK:" in text and "7 joints (3 unreachable)" in text
    assert "unreachable: 3 joints not welded: b1 (inside a sealed space)" in text
    assert main(["check", str(out / "plan.json"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and [u["id"] for u in report["unreachable"]] == SKIPPED


def test_check_fails_on_a_tampered_unreachable_list(
    sealed: ClampScene, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(plan_args(sealed, out, "--skip-unreachable", "--no-figures", "--json")) == 0
    summary = json.loads(capsys.readouterr().out)
    assert [u["id"] for u in summary["unreachable"]] == SKIPPED
    data = json.loads((out / "plan.json").read_text())

    dropped = dict(data, unreachable=data["unreachable"][1:])  # b1 neither listed nor visited
    (out / "dropped.json").write_text(json.dumps(dropped))
    assert main(["check", str(out / "dropped.json")]) == 1
    assert "FAIL sequence: joint b1 is never visited" in capsys.readouterr().out

    first = data["sequence"][0]
    both = dict(
        data, unreachable=[*data["unreachable"], {"id": first, "reason": "inside a sealed space"}]
    )
    (out / "both.json").write_text(json.dumps(both))
    assert main(["check", str(out / "both.json")]) == 1
    assert f"joint {first} is visited but also listed as unreachable" in capsys.readouterr().out


def test_config_key_skips_too(
    sealed: ClampScene, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "job.toml"
    cfg.write_text("[plan]\nskip_unreachable = true\n")
    out = tmp_path / "out"
    assert main(plan_args(sealed, out, "--config", str(cfg), "--no-figures", "--json")) == 0
    assert len(json.loads(capsys.readouterr().out)["unreachable"]) == 3
    # the plan records it, so --config plan.json repeats the run
    assert (
        main(
            plan_args(
                sealed, tmp_path / "again", "--config", str(out / "plan.json"), "--no-figures"
            )
        )
        == 0
    )


def test_demo_accepts_the_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "demo"
    rc = main(
        [
            "demo",
            "--out",
            str(out),
            "--local",
            "astar26",
            "--skip-unreachable",
            "--no-figures",
            "--no-cache",
            "--no-progress",
            "--json",
        ]
    )
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report["unreachable"] == []
    data = json.loads((out / "plan.json").read_text())
    assert (
        data["unreachable"] == []
        and data["parameters"]["config"]["plan"]["skip_unreachable"] is True
    )
