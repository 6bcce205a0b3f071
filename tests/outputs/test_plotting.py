"""The figures (:mod:`weldpath.plotting`): each writes its file, and the Figure it saved has
the panels, titles, axis labels, legend entries and drawn objects it promises. The Figure is
taken from the shared ``save`` on its way to disk (the functions return nothing)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mpl_toolkits.mplot3d.art3d import Line3DCollection
from tests.outputs.test_report import big_plan
from tests.pipeline.scenes import ClampScene, detour_planner, quick_legs, write_clamp_scene

import weldpath.plotting.aco_paths as aco_paths
import weldpath.plotting.convergence as convergence
import weldpath.plotting.grid_plot as grid_plot
import weldpath.plotting.plan_plot as plan_plot
from weldpath.environment import Environment, build_environment
from weldpath.local import plan_path
from weldpath.model.plan import Plan
from weldpath.pipeline import plan
from weldpath.pipeline.config import PlanParams
from weldpath.plotting import style
from weldpath.plotting.path_plot import save_path_figure


@pytest.fixture
def saved(monkeypatch: pytest.MonkeyPatch) -> list[tuple[Any, Path]]:
    """(figure, path) of every figure saved, in order; the files are still written."""
    figures: list[tuple[Any, Path]] = []

    def keep(fig: Any, path: Any) -> None:
        figures.append((fig, Path(path)))
        style.save(fig, path)

    for module in (aco_paths, convergence, grid_plot, plan_plot):
        monkeypatch.setattr(module, "save", keep)
    return figures


def _png(path: Path) -> None:
    assert path.stat().st_size > 5_000 and path.read_bytes()[:4] == b"\x89PNG"


def _legend(ax_or_fig: Any) -> list[str]:
    legend = ax_or_fig.get_legend() if hasattr(ax_or_fig, "get_legend") else None
    if legend is None:
        legend = ax_or_fig.legends[0]
    return [t.get_text() for t in legend.get_texts()]


def _mm_labels(ax: Any, z: bool = True) -> None:
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("X (mm)", "Y (mm)")
    assert ax.get_zlabel() == ("Z (mm)" if z else "")


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> ClampScene:
    return write_clamp_scene(tmp_path_factory.mktemp("plot-scene"))


@pytest.fixture(scope="module")
def env(scene: ClampScene) -> Environment:
    return build_environment(scene.workpiece, scene.joints)


@pytest.fixture(scope="module")
def clamp_plan(scene: ClampScene) -> Plan:
    return plan(
        scene.workpiece,
        scene.joints,
        PlanParams(local=detour_planner(), legs=quick_legs(), home=(0.0, -45.0, 30.0)),
    )


def test_convergence_labels_series_and_gaps(saved: list[tuple[Any, Path]], tmp_path: Path) -> None:
    out = tmp_path / "c.png"
    convergence.plot_convergence(
        {"best": [math.inf, 300.0, 250.0], "mean": [400.0, 350.0, 300.0]},
        out,
        "ACO, 3 iterations",
        xlabel="it",
        ylabel="length (mm)",
    )
    _png(out)
    ((fig, path),) = saved
    assert path == out
    (ax,) = fig.axes
    assert (ax.get_title(), ax.get_xlabel(), ax.get_ylabel()) == (
        "ACO, 3 iterations",
        "it",
        "length (mm)",
    )
    assert _legend(ax) == ["best (1 iterations without a value)", "mean"]
    best, mean = ax.get_lines()
    np.testing.assert_array_equal(best.get_xdata(), [1, 2, 3])
    assert math.isnan(best.get_ydata()[0]) and list(best.get_ydata()[1:]) == [300.0, 250.0]
    assert list(mean.get_ydata()) == [400.0, 350.0, 300.0]


def test_convergence_without_finite_values_says_so(
    saved: list[tuple[Any, Path]], tmp_path: Path
) -> None:
    convergence.plot_convergence({"best": [math.inf, math.inf]}, tmp_path / "c.png")
    ((fig, _),) = saved
    (ax,) = fig.axes
    assert "no finite values" in [t.get_text() for t in ax.texts]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("iteration", "path length (mm)")
    assert ax.get_title() == ""


def test_grid_figure_names_the_workpiece_and_the_grid(
    saved: list[tuple[Any, Path]], env: Environment, tmp_path: Path
) -> None:
    out = tmp_path / "grid.png"
    grid_plot.save_grid_figure(env, out)
    _png(out)
    ((fig, _),) = saved
    ax1, ax2 = fig.axes
    assert env.workpiece is not None
    n_tri, g = env.workpiece.n_triangles, env.grid
    assert ax1.get_title() == f"Workpiece: {n_tri} triangles, {len(env.joints)} joints (red)"
    assert ax2.get_title() == (
        f"Grid model: {g.obstacle_cells:,} obstacle cells of {g.cell:g} mm ({g.rule} rule)"
    )
    for ax in (ax1, ax2):
        _mm_labels(ax)
    assert "virtual joints" in _legend(ax2)
    ids = {t.get_text().strip() for t in ax2.texts}
    assert ids == {j.id for j in env.joints}


def test_path_figure_two_views_with_both_paths(
    saved: list[tuple[Any, Path]], env: Environment, tmp_path: Path
) -> None:
    a, b = env.virtual_of("1").position, env.virtual_of("2").position
    res = plan_path(env, a, b, "astar26")
    assert res.found
    raw = np.stack([a, (a + b) / 2 + [0, 0, 40], b])
    out = tmp_path / "path.png"
    save_path_figure(env, res, "1", "2", out, raw=raw)
    _png(out)
    ((fig, _),) = saved
    va, vb = fig.axes
    assert (va.get_title(), vb.get_title()) == ("View A", "View B (from above)")
    _mm_labels(va)
    _mm_labels(vb, z=False)  # seen from above: no z ticks or label
    assert fig._suptitle.get_text().startswith(f"1 -> 2 with astar26: {res.length:.2f} mm")
    assert _legend(va) == ["before shortcut", f"astar26: {res.length:.2f} mm"]
    drawn = va.get_lines()[1]
    np.testing.assert_allclose(np.column_stack(drawn.get_data_3d()), res.waypoints)


def test_plan_figure_route_legend_and_title(
    saved: list[tuple[Any, Path]], clamp_plan: Plan, scene: ClampScene, tmp_path: Path
) -> None:
    out = tmp_path / "plan.png"
    plan_plot.save_plan_figure(clamp_plan, scene.workpiece, out)
    _png(out)
    ((fig, _),) = saved
    va, vb = fig.axes
    assert (va.get_title(), vb.get_title()) == ("View A", "View B (from above)")
    _mm_labels(va)
    title = fig._suptitle.get_text()
    assert f"Collision-free weld route: {clamp_plan.total_length:.2f} mm" in title
    assert "home-" + "-".join(clamp_plan.sequence) + "-home" in title
    legend = _legend(fig)
    assert legend[:3] == [
        "torch path (dark: first leg, light: last)",
        "weld joint: id #order",
        "start",
    ]
    assert "home" in legend and {"plate", "clamp"} <= set(legend)
    for ax in (va, vb):  # one polyline per leg, every joint labelled with its place in the order
        (route,) = [c for c in ax.collections if isinstance(c, Line3DCollection)]
        lines = route._segments3d  # (the 3D polylines the collection was given)
        assert len(lines) == len(clamp_plan.legs)
        for line, leg in zip(lines, clamp_plan.legs):
            assert np.allclose(line, leg.waypoints)
        colours = route.get_colors()
        assert len(colours) == len(clamp_plan.legs) and not np.allclose(colours[0], colours[-1])
        labels = {t.get_text().strip() for t in ax.texts}
        assert labels == {f"{jid} #{k + 1}" for k, jid in enumerate(clamp_plan.sequence)}


def test_plan_figure_without_mesh_with_unreachable_and_a_long_order(
    saved: list[tuple[Any, Path]], tmp_path: Path
) -> None:
    p = big_plan(n=70, per_leg=3)
    plan_plot.save_plan_figure(p, None, tmp_path / "big.png")
    _png(tmp_path / "big.png")
    ((fig, _),) = saved
    title = fig._suptitle.get_text()
    assert title.splitlines()[1].endswith("...") and len(title.splitlines()[1]) == 110
    legend = _legend(fig)
    assert "unreachable, not welded (1)" in legend and "home" not in legend
    # more than 60 joints: ids only, no order numbers
    assert all("#" not in t.get_text() for t in fig.axes[0].texts)


def test_a_plan_of_many_welds_labels_its_ends_and_a_fine_mesh_has_no_edges(
    saved: list[tuple[Any, Path]], tmp_path: Path
) -> None:
    """Above LABEL_MAX joints only the route's first and last joint are labelled (the legend
    says where the ids are), and a mesh of more than EDGES_MAX visible triangles is drawn
    without edges; a coarse one keeps them."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from weldpath.inputs import Workpiece

    p = big_plan(n=plan_plot.LABEL_MAX + 30, per_leg=3)
    rng = np.random.default_rng(1)
    corner = rng.uniform(500, 3500, (plan_plot.EDGES_MAX + 10, 1, 3))
    fine = Workpiece.from_triangles(corner + rng.uniform(0, 5, (len(corner), 3, 3)), name="fine")
    coarse = Workpiece.from_triangles(fine.triangles[:100], name="coarse")
    for work in (fine, coarse):
        plan_plot.save_plan_figure(p, work, tmp_path / "many.png")
    (fig, _), (fig2, _) = saved
    ends = {p.sequence[0], p.sequence[-1]}
    for ax in fig.axes[:2]:
        assert {t.get_text().strip() for t in ax.texts} == ends
    assert "weld joint (first and last labelled; every id in plan.html)" in _legend(fig)

    def edged(f: Any) -> bool:
        (mesh,) = [c for c in f.axes[0].collections if isinstance(c, Poly3DCollection)]
        return bool(np.any(np.asarray(mesh.get_edgecolor())[:, 3] > 0))

    assert not edged(fig) and edged(fig2)


def test_local_paths_figure_crops_the_mesh_near_the_query(
    saved: list[tuple[Any, Path]], scene: ClampScene, tmp_path: Path
) -> None:
    paths = {"ACO": np.array([[-30.0, 0, 7], [0, 0, 70], [30, 0, 7]])}
    aco_paths.plot_local_paths(
        scene.workpiece, paths, {"3": paths["ACO"][0], "7": paths["ACO"][-1]}, tmp_path / "p.png"
    )
    _png(tmp_path / "p.png")
    ((fig, _),) = saved
    assert fig._suptitle is None  # no title given, none drawn
    va, _ = fig.axes
    assert _legend(va) == ["ACO"]
    assert {t.get_text().strip() for t in va.texts} == {"3", "7"}
    assert len(va.collections) >= 2  # the part and the clamp (two meshes), plus the joints


def test_a_figure_is_drawn_once_to_save_it(
    monkeypatch: pytest.MonkeyPatch, clamp_plan: Plan, scene: ClampScene, tmp_path: Path
) -> None:
    """``style.save`` lays the figure out and draws it once: with tight_layout's engine left
    on the figure, savefig drew it a second time first (every mesh triangle projected and
    made a path again: 3.6 of 6.9 s on a 300-weld car body)."""
    import matplotlib.figure

    draws = []
    real = matplotlib.figure.Figure.draw

    def counting(self: matplotlib.figure.Figure, renderer: Any) -> None:
        draws.append(self)
        real(self, renderer)

    monkeypatch.setattr(matplotlib.figure.Figure, "draw", counting)
    plan_plot.save_plan_figure(clamp_plan, scene.workpiece, tmp_path / "plan.png")
    _png(tmp_path / "plan.png")
    assert len(draws) == 1
