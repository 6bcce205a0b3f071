"""The in-process CLI runner of the tests says what a real ``weldpath`` process says, and
leaves nothing behind (logging, cwd, environment)."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import pytest
import trimesh
from tests.cli.helpers import run_cli, run_cli_subprocess


def _untimed(text: str) -> str:
    """``text`` without its wall-clock line (``build time ... s``)."""
    return "\n".join(ln for ln in text.splitlines() if not ln.startswith("build time"))


def test_in_process_and_subprocess_agree_on_codes_and_output(tmp_path: Path) -> None:
    mesh = tmp_path / "plate.stl"
    trimesh.creation.box(extents=(100, 100, 4)).export(mesh)
    joints = tmp_path / "joints.csv"
    joints.write_text("id,x,y,z\nA,-30,0,2\nFAR,0,0,30\n")  # a warning on stderr, then exit 0
    cases = [
        ("grid", "--mesh", "plate.stl", "--joints", "joints.csv"),  # relative to cwd
        ("check", "missing.json"),  # exit 2, a message
    ]
    for args in cases:
        here = run_cli(*args, cwd=tmp_path)
        real = run_cli_subprocess(*args, cwd=tmp_path)
        assert (here.returncode, _untimed(here.stdout), here.stderr) == (
            real.returncode,
            _untimed(real.stdout),
            real.stderr,
        ), args
    assert "FAR" in run_cli(*cases[0], cwd=tmp_path).stderr


def test_nothing_is_left_behind(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    root = logging.getLogger()
    handlers, level, cwd = root.handlers[:], root.level, os.getcwd()
    joints = tmp_path / "joints.csv"
    joints.write_text("id,x,y,z\nA,-30,0,2\nFAR,0,0,30\n")
    mesh = tmp_path / "plate.stl"
    trimesh.creation.box(extents=(100, 100, 4)).export(mesh)
    with caplog.at_level(logging.WARNING):
        r = run_cli(
            "-vv", "grid", "--mesh", mesh, "--joints", joints, cwd=tmp_path, env={"WP_T": "1"}
        )
    assert r.returncode == 0
    assert "weldpath: INFO:" in r.stderr or "weldpath: DEBUG:" in r.stderr
    assert "FAR" in caplog.text  # weldpath's records still reach caplog
    assert root.handlers == handlers and root.level == level and os.getcwd() == cwd
    assert "WP_T" not in os.environ
    assert logging.getLogger("weldpath").handlers == []


def test_the_parser_is_built_once_and_runs_leave_it_as_it_was(tmp_path: Path) -> None:
    """``main`` builds its parser once per process; a run leaves every default as it was (a
    list default handed to one run and grown there would leak into the next)."""
    import argparse

    from weldpath.cli import main as cli_main

    parser = cli_main._parser()
    assert cli_main._parser() is parser

    def defaults(p: argparse.ArgumentParser) -> list[tuple[str, str]]:
        out = []
        for action in p._actions:
            out.append((action.dest, repr(action.default)))
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    out += [(f"{name}.{d}", v) for d, v in defaults(sub)]
        return out

    before = defaults(parser)
    out = tmp_path / "out"
    assert run_cli("demo", "--out", out, "--no-figures", "--set", "seed=1").returncode == 0
    assert run_cli("plan", "--joints", "missing.csv", "--out", tmp_path / "o2").returncode == 2
    assert run_cli("check", out / "plan.json").returncode == 0
    assert defaults(parser) == before
    assert cli_main._parser() is parser
