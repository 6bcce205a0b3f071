"""weldpath batch: the jobs file, planning every job, failures, skipping unchanged jobs."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from tests.cli.helpers import CliRun, run_cli, run_cli_subprocess
from weldpath.batch.jobs import INPUTS_KEY, read_jobs, run_batch, write_summary
from weldpath.errors import InputError
from weldpath.outputs.plan_file import read_plan


def test_jobs_file_paths_are_relative_to_it_and_layers_merge(jobs_file: Path) -> None:
    jobs = read_jobs(jobs_file)
    assert [j.name for j in jobs] == ["paper", "points", "broken"]
    assert jobs[0].meshes == (jobs_file.parent / "paper" / "part.stl",)
    assert jobs[1].meshes == ()
    assert jobs[1].params == {"legs": {"mode": "all"}, "plan": {"seed": 2, "closed": True}}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "[[job]]\nname = 'a'\njoints = 'j.csv'\n[[job]]\nname = 'a'\njoints = 'j.csv'\n",
            "duplicate job name",
        ),
        ("[[job]]\nname = 'a/b'\njoints = 'j.csv'\n", "folder name"),
        ("[[job]]\nname = 'a'\n", "joints"),
        ("[[job]]\nname = 'a'\njoints = 'j.csv'\nmesh = 'x.stl'\n", "unknown key 'mesh'"),
        ("[defaults]\nseed = 1\n", "unknown key 'seed'"),
        ("title = 'x'\n", "unknown table"),
        ("[defaults]\n", "no jobs"),
        ("[[job]]\nname = 'a'\njoints = 'j.csv'\nunits = 'ft'\n", "units"),
    ],
)
def test_bad_jobs_files_name_the_problem(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "jobs.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=message) as err:
        read_jobs(path)
    assert str(path) in str(err.value)


def test_every_job_planned_a_failing_one_reported_and_unchanged_ones_skipped(
    jobs_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    jobs = read_jobs(jobs_file)
    # a leg cache of this test's own: the re-planned jobs below (what is under test is which
    # jobs are planned, not the legs) take their legs from it; cache and cache_dir are
    # execution knobs (batch.EXECUTION_KEYS), so the "no cache" run below must still skip
    cached = {"legs": {"cache": True, "cache_dir": str(tmp_path / "cache")}}
    first = run_batch(jobs, out, cached)
    assert [r.status for r in first] == ["planned", "planned", "failed"]
    assert "missing.csv" in (first[2].error or "")
    plan = read_plan(out / "paper" / "plan.json")
    assert set(plan.parameters[INPUTS_KEY]) == {"parameters_sha256", "weldpath"}
    assert plan.joints_file is not None and plan.joints_file.path.endswith("joints.csv")
    files = write_summary(first, out)
    rows = list(csv.DictReader(files["csv"].open(encoding="utf-8")))
    assert [r["status"] for r in rows] == ["planned", "planned", "failed"]
    assert float(rows[0]["length_mm"]) == pytest.approx(plan.total_length, rel=1e-5)
    assert rows[0]["cycle_time_s"] and rows[0]["unreachable"] == "0"
    assert "broken" in files["html"].read_text(encoding="utf-8")

    again = run_batch(jobs, out, cached)
    assert [r.status for r in again] == ["skipped", "skipped", "failed"]
    assert again[0].plan is not None and again[0].plan.total_length == plan.total_length
    # execution knobs do not make a job stale; the parameters and the joint file do
    assert run_batch(jobs, out, {"legs": {"cache": False, "workers": 1}})[0].status == "skipped"
    seed5 = run_batch(jobs, out, {"legs": cached["legs"], "plan": {"seed": 5}})
    assert seed5[0].status == "planned"
    assert seed5[0].plan is not None and seed5[0].plan.parameters["seed"] == 5
    joints = jobs_file.parent / "paper" / "joints.csv"
    joints.write_text(joints.read_text(encoding="utf-8") + "\n", encoding="utf-8")
    assert [r.status for r in run_batch(jobs, out, cached)][:2] == ["planned", "planned"]
    assert run_batch(jobs, out, cached, force=True)[1].status == "planned"


def test_cli_writes_the_figures_and_the_summary(jobs_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    # the end-to-end `weldpath batch` process; the bad jobs file in-process
    r: CliRun = run_cli_subprocess("batch", jobs_file, "--out", out, "--no-cache", "--json")
    assert r.returncode == 1, r.stderr  # one job failed, the others are planned
    report = json.loads(r.stdout)
    assert [j["status"] for j in report["jobs"]] == ["planned", "planned", "failed"]
    for f in ("plan.json", "plan.png", "plan.html"):
        assert (out / "paper" / f).is_file()
    assert (out / "summary.csv").is_file() and (out / "summary.html").is_file()
    bad = tmp_path / "bad.toml"
    bad.write_text("[[job]]\nname = 'x'\n", encoding="utf-8")
    r = run_cli("batch", bad, "--out", out)
    assert r.returncode == 2 and "joints" in r.stderr


def test_the_parameters_hash_ignores_process_counts_only() -> None:
    """A job is up to date whatever processes its gun search and arm legs ran in; any
    parameter that decides the plan changes the hash."""
    import dataclasses

    from weldpath.batch.jobs import parameters_sha256
    from weldpath.pipeline.config import PlanParams

    a = PlanParams.from_options(gun="c-gun", arm="kr210")
    counts = dataclasses.replace(
        a,
        gun=dataclasses.replace(a.gun, workers=1),
        arm=dataclasses.replace(a.arm, legs=dataclasses.replace(a.arm.legs, workers=1)),
    )
    assert parameters_sha256(counts) == parameters_sha256(a)
    rounds = dataclasses.replace(a, gun=dataclasses.replace(a.gun, reroute_rounds=0))
    assert parameters_sha256(rounds) != parameters_sha256(a)
    iters = dataclasses.replace(
        a, arm=dataclasses.replace(a.arm, legs=dataclasses.replace(a.arm.legs, iterations=10))
    )
    assert parameters_sha256(iters) != parameters_sha256(a)
