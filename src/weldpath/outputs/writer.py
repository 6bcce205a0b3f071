"""Writing a plan as ``weldpath plan`` does: provenance recorded, verified by ``weldpath
check``'s rules against the triangles in memory, then plan.json and the figures.

:func:`weldpath.plan` (:func:`weldpath.pipeline.plan_job`), ``weldpath plan``, ``demo`` and
``batch`` all go through :func:`record_inputs` and :func:`verify_plan`, so a plan that fails
its own check is never returned from the files or written.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from weldpath.inputs import Workpiece
from weldpath.model.plan import Plan

#: Files ``weldpath plan`` may write into --out (replaced together, stale ones removed).
PLAN_OUTPUTS = (
    "plan.json",
    "plan.png",
    "plan.html",
    "convergence.png",
    "gun.stl",
    "gun.toml",
    "robot",
)


def plan_outputs(no_figures: bool) -> tuple[str, ...]:
    """The files a plan run may write (a user's own file of such a name stops it first)."""
    return PLAN_OUTPUTS[:1] if no_figures else PLAN_OUTPUTS


def record_inputs(
    plan: Plan, joints_path: str | os.PathLike[str] | None, units: str = "mm"
) -> Plan:
    """``plan`` with its provenance: the joints' canonical hash, the units of the input files
    and the joint file with its sha256."""
    from weldpath.inputs.mesh import file_sha256
    from weldpath.model.plan import FileRef, joints_digest

    return dataclasses.replace(
        plan,
        joints_sha256=joints_digest(plan.joints),
        input_units=units,
        joints_file=(
            FileRef(os.path.abspath(joints_path), file_sha256(Path(joints_path)))
            if joints_path is not None
            else None
        ),
    )


def verify_plan(plan: Plan, workpiece: Workpiece | None) -> None:
    """Run ``weldpath check``'s rules on a plan just computed, against the triangles in
    memory; raise :class:`PlanVerificationError` (nothing is written) if any fails."""
    from weldpath.check.plan import check_plan
    from weldpath.errors import PlanVerificationError

    tris = workpiece.triangles if workpiece is not None else None
    report = check_plan(plan, triangles=tris, check_meshes=workpiece is not None)
    if not report.ok:
        shown = "; ".join(str(f) for f in report.failures[:5])
        more = f" (and {len(report.failures) - 5} more)" if len(report.failures) > 5 else ""
        raise PlanVerificationError(
            f"the plan fails its own check, not written: {shown}{more}", report.failures
        )


def write_outputs(
    plan: Plan,
    workpiece: Workpiece | None,
    out: Path,
    no_figures: bool = False,
    mesh_names: tuple[str, ...] = (),
    final: Path | None = None,
    joints_path: Path | None = None,
    units: str = "mm",
) -> tuple[Plan, dict[str, Path]]:
    """Record the inputs in ``plan``, verify it, and write plan.json and, unless
    ``no_figures``, plan.png, plan.html and convergence.png into ``out``; shared by ``plan``,
    ``demo`` and ``batch``. Returns the plan as written and the files by kind."""
    result = record_inputs(plan, joints_path, units)
    if no_figures:
        verify_plan(result, workpiece)
        result, files = _write_files(result, workpiece, out, final, no_figures)
    else:
        from weldpath.util.pool import forked_task

        history = _history(result)

        # the figures (seconds on a car body, and matplotlib's import) are drawn in a forked
        # process while the plan is verified and the other files are written; into the
        # staging folder only, so a plan that fails is still not written
        def figures() -> None:
            from weldpath.plotting.plan_plot import save_plan_figure

            save_plan_figure(result, workpiece, out / "plan.png", mesh_names=mesh_names)
            if history:
                _convergence(result, history, out / "convergence.png")

        with forked_task(figures) as drawn:
            verify_plan(result, workpiece)
            written, files = _write_files(result, workpiece, out, final, no_figures)
            if history:
                files["convergence"] = out / "convergence.png"
            drawn()
        result = written
    if final is not None:
        files = {k: final / Path(v).name for k, v in files.items()}
    return result, files


def _write_files(
    result: Plan, workpiece: Workpiece | None, out: Path, final: Path | None, no_figures: bool
) -> tuple[Plan, dict[str, Path]]:
    """The verified plan's plan.json and, unless ``no_figures``, plan.html into ``out`` (with
    the figures' names: :func:`write_outputs` draws them beside); the plan as written."""
    from weldpath.outputs.plan_file import write_plan

    if final is not None:  # (verified where the files are now; recorded where they go)
        result = _at_final(result, out, final)
    files = {"plan": write_plan(result, out / "plan.json", base_dir=final or out)}
    if not no_figures:
        from weldpath.outputs.html import write_plan_html

        files["png"] = out / "plan.png"
        files["html"] = write_plan_html(result, workpiece, out / "plan.html")
    return result, files


def _history(plan: Plan) -> list[float]:
    """The sequencer's best-so-far history worth a chart (two values or more), else []."""
    seq = plan.statistics.sequencer
    history = [h for h in seq.history if h is not None] if seq is not None else []
    return history if len(history) > 1 else []


def _convergence(plan: Plan, history: list[float], path: Path) -> None:
    from weldpath.plotting.convergence import plot_convergence

    seq = plan.statistics.sequencer
    assert seq is not None
    plot_convergence(
        {f"{seq.name}: best length": history},
        path,
        title=f"Iterative process of the {seq.name} sequencer (cf. Fig. 11)",
        xlabel="iteration",
        ylabel=_history_label(plan),
    )


def _at_final(plan: Plan, out: Path, final: Path) -> Plan:
    """``plan`` with the inputs written into the staging folder ``out`` (the demo's scene)
    recorded at the place they are moved to, ``final``."""
    from weldpath.model.plan import FileRef

    def moved(path: str) -> str:
        p = Path(os.path.abspath(path))
        if p.parent == Path(os.path.abspath(out)):
            return os.path.abspath(final / p.name)
        return str(p)

    return dataclasses.replace(
        plan,
        joints_file=(
            None
            if plan.joints_file is None
            else FileRef(moved(plan.joints_file.path), plan.joints_file.sha256)
        ),
        meshes=tuple(FileRef(moved(m.path), m.sha256) for m in plan.meshes),
    )


def _history_label(plan: Plan) -> str:
    """The convergence chart's y label in the objective's unit."""
    if plan.objective is not None and plan.objective.name == "time":
        return "leg motion time (s)"
    return "route length (mm)"
