"""Many jobs at once: a jobs file (TOML), every job planned into its own folder, a summary.

A job is a mesh set, a joint file and parameters, e.g. one per robot station. The jobs file
(paths relative to it; docs/cluster.md has the full description)::

    [defaults]                      # optional, applies to every job (below the job's own)
    config = "common.toml"          # a configuration file (TOML, or a plan.json to repeat)
    [defaults.params]               # inline parameters in the configuration layout
    legs = { mode = "all" }

    [[job]]
    name = "station-1"              # the job's folder under --out: letters, digits, . _ -
    meshes = ["st1/part.stl", "st1/clamps.stl"]   # omitted or []: no mesh, straight legs
    joints = "st1/joints.csv"
    units = "mm"                    # optional: of the mesh and joint files (mm, m, in)
    config = "st1/weldpath.toml"    # optional
    [job.params]                    # optional
    plan = { seed = 1, skip_unreachable = true }

Parameters, in increasing precedence: the defaults, ``defaults.config``, ``defaults.params``,
the job's ``config``, the job's ``params``, then the caller's overrides (``--no-cache``...).

**Skipping unchanged jobs.** A plan records the sha256 of its meshes (``workpiece.meshes``),
of its joint file (``workpiece.joints``) and the files' units (``workpiece.units``); a batch
adds ``parameters.inputs`` (docs/plan-format.md): a sha256 of the parameters that decide the
result and the weldpath version. A job whose folder already holds a plan with the same hashes
is not planned again.

**Where jobs run.** Without a Dask client the jobs run one after another in this process,
each planning its legs on the process pool. With a client (:func:`run_batch` ``client=``)
every job is one task on the cluster: the inputs (triangles and joints, a few MB) travel with
the task, the worker plans the whole job and returns the plan, and this process writes the
files. Tasks are retried, and the tasks of a lost worker run again elsewhere.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import html
import io
import json
import logging
import re
import time
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from weldpath.errors import InputError, PlanFileError, WeldpathError
from weldpath.inputs import Joint, Workpiece
from weldpath.inputs.files import MAX_MESH_BYTES, open_regular, read_text
from weldpath.inputs.ids import csv_cell
from weldpath.inputs.joints import UNITS
from weldpath.model.plan import Plan
from weldpath.model.summary import PlanSummary
from weldpath.outputs.atomic import atomic_write_text
from weldpath.pipeline.config import PlanParams, config_layer, merge_layers
from weldpath.util.builder import check_keys

log = logging.getLogger(__name__)

#: ``[legs]`` keys that change how legs are run, never the plan: left out of the parameter hash.
EXECUTION_KEYS: tuple[str, ...] = ("workers", "batch_size", "serial_below", "cache", "cache_dir")
#: Key of :attr:`Plan.parameters` holding the input hashes of a batch job.
INPUTS_KEY = "inputs"
#: The files a batch writes into ``--out`` beside the job folders.
SUMMARY_FILES = ("summary.csv", "summary.html")
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
_JOB_KEYS = ("name", "meshes", "joints", "units", "config", "params")
_DEFAULT_KEYS = ("config", "params")

#: ``writer(plan, workpiece, job, folder) -> (plan as written, files by kind)``
Writer = Callable[[Plan, "Workpiece | None", "JobSpec", Path], tuple[Plan, dict[str, Path]]]


@dataclass(frozen=True)
class JobSpec:
    """One job of a jobs file: absolute paths and its merged parameter layers."""

    name: str
    meshes: tuple[Path, ...]
    joints: Path
    params: dict[str, Any]  #: nested parameters (configuration layout), all layers merged
    source: str  #: "FILE: job NAME", for messages
    units: str = "mm"  #: units of the mesh and joint files


@dataclass
class JobResult:
    """What became of one job: ``status`` "planned", "skipped" (unchanged) or "failed"."""

    name: str
    status: str
    folder: Path
    plan: Plan | None = None
    error: str | None = None
    time_s: float | None = None  #: the plan's total planning time
    files: dict[str, Path] = field(default_factory=dict)


# -- the jobs file ---------------------------------------------------------------------------


def read_jobs(path: str | Path) -> list[JobSpec]:
    """Read and check a jobs file (layout in the module docstring); :class:`InputError` names
    the file, the job and the key."""
    p = Path(path)
    try:
        data = tomllib.loads(read_text(p, "jobs file", kind="TOML"))  # no device, FIFO, ...
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"invalid TOML: {exc}", path=str(p)) from None
    base = p.parent
    for key in data:
        if key not in ("defaults", "job"):
            raise InputError(
                f"unknown table [{key}]; a jobs file has [defaults] and [[job]] tables", path=str(p)
            )
    defaults = data.get("defaults", {})
    if not isinstance(defaults, dict):
        raise InputError("[defaults] must be a table", path=str(p))
    _check_keys(defaults, _DEFAULT_KEYS, "[defaults]", p)
    layers = _layers(defaults, base, "[defaults]", p)
    jobs = data.get("job")
    if not isinstance(jobs, list) or not jobs or not all(isinstance(j, dict) for j in jobs):
        raise InputError("no jobs: add one [[job]] table per job", path=str(p))
    out: list[JobSpec] = []
    seen: set[str] = set()
    for k, job in enumerate(jobs):
        where = f"[[job]] {k + 1}"
        name = job.get("name")
        if not isinstance(name, str) or not _NAME.fullmatch(name):
            raise InputError(
                f"{where}: name must be a folder name (letters, digits, . _ -), got {name!r}",
                path=str(p),
            )
        where = f"job {name!r}"
        if name.lower() in SUMMARY_FILES:
            raise InputError(
                f"{where}: the batch writes its summary under this name; name the job otherwise",
                path=str(p),
            )
        if name in seen:
            raise InputError(f"{where}: duplicate job name", path=str(p))
        seen.add(name)
        _check_keys(job, _JOB_KEYS, where, p)
        meshes = job.get("meshes", [])
        if isinstance(meshes, str):
            meshes = [meshes]
        if not isinstance(meshes, list) or not all(isinstance(m, str) for m in meshes):
            raise InputError(f"{where}: meshes must be a list of file names", path=str(p))
        joints = job.get("joints")
        if not isinstance(joints, str):
            raise InputError(f'{where}: joints = "FILE" is required', path=str(p))
        units = job.get("units", "mm")
        if units not in UNITS:
            raise InputError(
                f"{where}: units must be one of {', '.join(UNITS)}, got {units!r}", path=str(p)
            )
        params: dict[str, Any] = {}
        for layer in (*layers, *_layers(job, base, where, p)):
            params = merge_layers(params, layer)
        out.append(
            JobSpec(
                name, tuple(base / m for m in meshes), base / joints, params, f"{p}: {where}", units
            )
        )
    return out


def _check_keys(table: dict[str, Any], known: Sequence[str], where: str, path: Path) -> None:
    check_keys(table, known, where, str(path))


def _layers(table: dict[str, Any], base: Path, where: str, path: Path) -> list[dict[str, Any]]:
    """The parameter layers of a [defaults] or [[job]] table: its config file, then params."""
    layers = []
    config = table.get("config")
    if config is not None:
        if not isinstance(config, str):
            raise InputError(f"{where}: config must be a file name", path=str(path))
        layers.append(config_layer(base / config, explicit=True))
    params = table.get("params", {})
    if not isinstance(params, dict):
        raise InputError(f"{where}: params must be a table", path=str(path))
    if params:  # (checked with the other layers: alone it may name another planner's field)
        layers.append(params)
    return layers


def job_params(spec: JobSpec, overrides: dict[str, Any] | None = None) -> PlanParams:
    """The job's parameters with ``overrides`` (nested layout) on top."""
    return PlanParams.from_dict(merge_layers(spec.params, overrides or {}), source=spec.source)


# -- hashes: is a job's plan up to date? -----------------------------------------------------


def file_sha256(path: Path) -> str:
    """Hex sha256 of a file's bytes (:class:`InputError` if it cannot be read)."""
    h = hashlib.sha256()
    try:
        with open_regular(path, "input file", MAX_MESH_BYTES) as fh:  # checked before hashing
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", path=str(path)) from None
    return h.hexdigest()


def parameters_sha256(params: PlanParams) -> str:
    """sha256 of the parameters that decide a plan (all but :data:`EXECUTION_KEYS`, and the
    process counts of the gun's search and the arm's legs, which the plan does not depend
    on)."""
    data = params.to_dict()
    data["legs"] = {k: v for k, v in data["legs"].items() if k not in EXECUTION_KEYS}
    if "gun" in data:
        data["gun"] = {k: v for k, v in data["gun"].items() if k != "workers"}
    arm_legs = data.get("arm", {}).get("legs")
    if isinstance(arm_legs, dict):
        data["arm"] = {**data["arm"], "legs": {k: v for k, v in arm_legs.items() if k != "workers"}}
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def job_inputs(spec: JobSpec, params: PlanParams) -> dict[str, Any]:
    """Everything a job's plan is compared on: the hashes of its files and units (which the
    plan holds in ``workpiece``) and what it records in ``parameters.inputs``."""
    from weldpath.util.version import __version__

    return {
        "meshes_sha256": [file_sha256(m) for m in spec.meshes],
        "joints_sha256": file_sha256(spec.joints),
        "units": spec.units,
        "parameters_sha256": parameters_sha256(params),
        "weldpath": __version__,
    }


#: The keys of :func:`job_inputs` a plan records in ``parameters.inputs``.
RECORDED: tuple[str, ...] = ("parameters_sha256", "weldpath")


def up_to_date(plan_path: Path, inputs: dict[str, Any]) -> Plan | None:
    """The plan at ``plan_path`` if it was made from exactly ``inputs``, else None."""
    if not plan_path.is_file():
        return None
    from weldpath.outputs.plan_file import read_plan

    try:
        plan = read_plan(plan_path)
    except PlanFileError as exc:
        log.info("re-planning: %s", exc)
        return None
    recorded = plan.parameters.get(INPUTS_KEY)
    if not isinstance(recorded, dict) or plan.joints_file is None:
        return None
    same = (
        [m.sha256 for m in plan.meshes] == inputs["meshes_sha256"]
        and plan.joints_file.sha256 == inputs["joints_sha256"]
        and plan.input_units == inputs["units"]
        and all(recorded.get(k) == inputs[k] for k in RECORDED)
    )
    return plan if same else None


def with_inputs(plan: Plan, inputs: dict[str, Any]) -> Plan:
    """``plan`` recording the :data:`RECORDED` keys of ``inputs`` in ``parameters.inputs``."""
    record = {k: inputs[k] for k in RECORDED}
    return dataclasses.replace(plan, parameters={**plan.parameters, INPUTS_KEY: record})


# -- running ---------------------------------------------------------------------------------


def plan_one(
    workpiece: Workpiece | None,
    joints: list[Joint],
    params: PlanParams,
    executor: Any = None,
    progress: bool = False,
) -> Plan:
    """Plan one job (:func:`weldpath.pipeline.plan`)."""
    from weldpath.pipeline import plan

    return plan(workpiece, joints, params, executor=executor, progress=progress)


def _remote_job(
    workpiece: Workpiece | None, joints: list[Joint], params: PlanParams
) -> Plan | WeldpathError:
    """A whole job on a Dask worker. Legs are planned in the worker's own process (worker
    processes cannot start a pool), which changes nothing in the plan; the recorded
    ``legs.workers`` is put back. A :class:`WeldpathError` is returned, not raised: bad input
    fails the same way on a retry, so Dask should not retry it."""
    try:
        single = dataclasses.replace(params, legs=dataclasses.replace(params.legs, workers=1))
        plan = plan_one(workpiece, joints, single)
    except WeldpathError as exc:
        return exc
    config = plan.parameters.get("config", {})
    if isinstance(config.get("legs"), dict):
        config["legs"]["workers"] = params.legs.workers
    return plan


@dataclass
class _Prepared:
    spec: JobSpec
    params: PlanParams
    inputs: dict[str, Any]
    workpiece: Workpiece | None
    joints: list[Joint]


def run_batch(
    jobs: Sequence[JobSpec],
    out: str | Path,
    overrides: dict[str, Any] | None = None,
    client: Any = None,
    writer: Writer | None = None,
    force: bool = False,
    retries: int = 3,
    progress: bool = False,
    on_result: Callable[[JobResult], None] | None = None,
) -> list[JobResult]:
    """Plan every job into ``out/NAME/``; return one :class:`JobResult` per job, in order.

    Jobs whose plan is up to date are skipped unless ``force``. A failing job (bad input, no
    path, a crash) is reported in its result and the others go on. ``client``: a Dask client
    to run each job as one task (``retries`` re-runs); default: one after another here.
    ``writer(plan, workpiece, job, folder)`` records the joint file in the plan and writes
    the job's files (default: :func:`write_plan_only`; the CLI also verifies the plan and
    draws the figures).
    ``on_result`` is called as each job finishes.
    """
    from weldpath.inputs import load_workpiece, read_joints

    root = Path(out)
    write = writer or write_plan_only
    results: dict[str, JobResult] = {}

    def done(res: JobResult) -> None:
        results[res.name] = res
        if on_result is not None:
            on_result(res)

    todo: list[_Prepared] = []
    for spec in jobs:
        folder = root / spec.name
        try:
            params = job_params(spec, overrides)
            inputs = job_inputs(spec, params)
            old = None if force else up_to_date(folder / "plan.json", inputs)
            if old is not None:
                done(
                    JobResult(
                        spec.name,
                        "skipped",
                        folder,
                        old,
                        None,
                        old.times.get("total"),
                        {"plan": folder / "plan.json"},
                    )
                )
                continue
            workpiece = load_workpiece(list(spec.meshes), units=spec.units) if spec.meshes else None
            todo.append(
                _Prepared(
                    spec, params, inputs, workpiece, read_joints(spec.joints, units=spec.units)
                )
            )
        except WeldpathError as exc:
            done(JobResult(spec.name, "failed", folder, error=str(exc)))

    def finish(job: _Prepared, outcome: Plan | BaseException) -> None:
        folder = root / job.spec.name
        if isinstance(outcome, BaseException):
            log.debug("job %s failed", job.spec.name, exc_info=outcome)
            kind = "" if isinstance(outcome, WeldpathError) else f"{type(outcome).__name__}: "
            done(JobResult(job.spec.name, "failed", folder, error=f"{kind}{outcome}"))
            return
        plan = with_inputs(outcome, job.inputs)
        try:
            plan, files = write(plan, job.workpiece, job.spec, folder)
        except (OSError, WeldpathError) as exc:
            done(JobResult(job.spec.name, "failed", folder, plan, f"writing: {exc}"))
            return
        done(
            JobResult(job.spec.name, "planned", folder, plan, None, plan.times.get("total"), files)
        )

    if client is None:
        for job in todo:
            try:
                outcome: Plan | BaseException = plan_one(
                    job.workpiece, job.joints, job.params, progress=progress
                )
            except Exception as exc:  # one job's failure, whatever it is, is reported
                outcome = exc
            finish(job, outcome)
    else:
        _run_on_cluster(client, todo, finish, retries)
    return [results[spec.name] for spec in jobs]


def _run_on_cluster(
    client: Any,
    todo: list[_Prepared],
    finish: Callable[[_Prepared, Plan | BaseException], None],
    retries: int,
) -> None:
    """Every job one task on the cluster; results handled as they come in."""
    from weldpath.distributed import require_distributed

    distributed = require_distributed()
    futures = {}
    for job in todo:
        fut = client.submit(
            _remote_job,
            job.workpiece,
            job.joints,
            job.params,
            retries=retries,
            pure=False,
            key=f"weldpath-job-{job.spec.name}-{time.time_ns()}",
        )
        futures[fut] = job
    try:
        for fut in distributed.as_completed(list(futures)):
            job = futures[fut]
            try:
                outcome = fut.result()
            except Exception as exc:  # the task failed on every retry
                outcome = exc
            finish(job, outcome)
    except BaseException:
        client.cancel(list(futures))
        raise


def write_plan_only(
    plan: Plan, workpiece: Workpiece | None, job: JobSpec, folder: Path
) -> tuple[Plan, dict[str, Path]]:
    """The default writer: ``folder/plan.json``, as ``weldpath plan`` writes it (the job's
    joint file and units recorded, verified by the check's rules first; no figures)."""
    from weldpath.outputs.plan_file import write_plan
    from weldpath.outputs.writer import record_inputs, verify_plan

    plan = record_inputs(plan, job.joints.resolve(), job.units)
    verify_plan(plan, workpiece)
    return plan, {"plan": write_plan(plan, folder / "plan.json")}


# -- the summary -----------------------------------------------------------------------------

SUMMARY_COLUMNS: tuple[str, ...] = (
    "job",
    "status",
    "joints",
    "welded",
    "unreachable",
    "length_mm",
    "cycle_time_s",
    "lower_bound_mm",
    "gap",
    "optimal",
    "time_s",
    "folder",
    "unreachable_ids",
    "error",
)


def summary_rows(results: Sequence[JobResult], out: str | Path) -> list[dict[str, Any]]:
    """One row per job (:data:`SUMMARY_COLUMNS`, and ``link``: the job's plan.html or
    plan.json relative to ``out``); numbers are None where unknown."""
    rows = []
    for r in results:
        p = r.plan if r.status != "failed" else None
        row: dict[str, Any] = dict.fromkeys(SUMMARY_COLUMNS)
        row.update(
            job=r.name,
            status=r.status,
            error=r.error,
            time_s=r.time_s,
            folder=_relative(r.folder, Path(out)),
        )
        row["link"] = next(
            (
                _relative(r.folder / f, Path(out))
                for f in ("plan.html", "plan.json")
                if (r.folder / f).is_file()
            ),
            None,
        )
        if p is not None:
            ps = PlanSummary.of(p)
            row.update(
                joints=ps.joints,
                welded=ps.welded,
                unreachable=len(ps.unreachable),
                unreachable_ids=" ".join(u.id for u in ps.unreachable),
                length_mm=ps.total_length,
                lower_bound_mm=ps.lower_bound,
                gap=ps.gap,
                optimal=ps.optimal,
                cycle_time_s=ps.cycle_time.total if ps.cycle_time is not None else None,
            )
        rows.append(row)
    return rows


def _relative(path: Path, base: Path) -> str:
    try:
        return str(path.relative_to(base))
    except ValueError:
        return str(path)


def _cell(v: Any, digits: int = 2) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def write_summary(results: Sequence[JobResult], out: str | Path) -> dict[str, Path]:
    """Write ``summary.csv`` and ``summary.html`` into ``out`` (atomically)."""
    root = Path(out)
    rows = summary_rows(results, root)
    buf = io.StringIO()
    w = csv.DictWriter(
        buf, fieldnames=list(SUMMARY_COLUMNS), lineterminator="\n", extrasaction="ignore"
    )
    w.writeheader()
    for row in rows:
        w.writerow({k: _csv_cell(v) for k, v in row.items()})
    csv_path = atomic_write_text(root / "summary.csv", buf.getvalue())
    html_path = atomic_write_text(root / "summary.html", _summary_html(rows))
    return {"csv": csv_path, "html": html_path}


def _csv_cell(v: Any) -> Any:
    """A summary value as a CSV cell (text made safe from spreadsheet formulas)."""
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return csv_cell(v) if isinstance(v, str) else v


def _summary_html(rows: list[dict[str, Any]]) -> str:
    heads = (
        "job",
        "status",
        "joints",
        "welded",
        "unreachable",
        "length (mm)",
        "cycle time (s)",
        "gap (%)",
        "optimal",
        "time (s)",
        "note",
    )
    body = []
    for r in rows:
        gap = None if r["gap"] is None else 100 * r["gap"]
        note = r["error"] or (f"not welded: {r['unreachable_ids']}" if r["unreachable_ids"] else "")
        link = (
            f'<a href="{html.escape(r["link"])}">{html.escape(r["job"])}</a>'
            if r["status"] != "failed" and r["link"]
            else html.escape(r["job"])
        )
        cells = [
            link,
            html.escape(r["status"]),
            _cell(r["joints"]),
            _cell(r["welded"]),
            _cell(r["unreachable"]),
            _cell(r["length_mm"]),
            _cell(r["cycle_time_s"]),
            _cell(gap),
            _cell(r["optimal"]),
            _cell(r["time_s"]),
            html.escape(note),
        ]
        cls = f' class="{r["status"]}"'
        body.append(f"<tr{cls}>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    return (
        '<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>weldpath batch'
        "</title>\n<style>body{font-family:sans-serif}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
        "td:first-child,td:nth-child(2),td:last-child{text-align:left}"
        "tr.failed{background:#fdd}tr.skipped{color:#666}</style></head>\n<body>"
        f"<h1>weldpath batch: {len(rows)} jobs</h1>\n<table><tr>"
        + "".join(f"<th>{h}</th>" for h in heads)
        + "</tr>\n"
        + "\n".join(body)
        + "\n</table></body></html>\n"
    )
