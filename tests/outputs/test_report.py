"""plan.html, the report: content and size without a browser, then in headless Chromium."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from tests.outputs.browser import colours, load, require_browser
from tests.pipeline.scenes import ClampScene, detour_planner, quick_legs, write_clamp_scene

from weldpath.model.plan import CycleTime, Leg, Objective, Plan, PlanJoint, Unreachable
from weldpath.model.statistics import PlanStatistics, SequencerStats
from weldpath.outputs.html import decimate, report_html, write_plan_html
from weldpath.pipeline import plan
from weldpath.pipeline.config import PlanParams

ROW = re.compile(r'<tr class="leg[ "]')


@pytest.fixture(scope="module")
def clamp_scene(tmp_path_factory: pytest.TempPathFactory) -> ClampScene:
    return write_clamp_scene(tmp_path_factory.mktemp("report") / "scene")


@pytest.fixture(scope="module")
def clamp_plan(clamp_scene: ClampScene) -> Plan:
    return plan(
        clamp_scene.workpiece,
        clamp_scene.joints,
        PlanParams(local=detour_planner(), legs=quick_legs(), approach=25.0),
    )


def big_plan(n: int = 4000, per_leg: int = 8) -> Plan:
    """A synthetic plan of ``n`` welds whose legs have ``per_leg`` waypoints."""
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 4000, (n, 3))
    joints = tuple(
        PlanJoint(
            f"w{k:04d}",
            p,
            p + np.array([0, 0, 8.0]),
            np.array([0, 0, 1.0]),
            p + np.array([0, 0, 30.0]),
        )
        for k, p in enumerate(pos)
    )
    legs = []
    for k in range(n - 1):
        a, b = joints[k].approach, joints[k + 1].approach
        assert a is not None and b is not None
        t = np.linspace(0, 1, per_leg)[:, None]
        wp = a + t * (b - a) + np.sin(np.pi * t) * rng.normal(0, 20, 3)
        legs.append(
            Leg(
                joints[k].id,
                joints[k + 1].id,
                float(np.linalg.norm(np.diff(wp, axis=0), axis=1).sum()),
                wp,
                "lazy-theta" if k % 3 else "straight",
                7.5,
                0.4,
            )
        )
    total = sum(leg.length for leg in legs)
    return Plan(
        joints=joints,
        sequence=tuple(j.id for j in joints),
        closed=False,
        legs=tuple(legs),
        total_length=total,
        lower_bound=0.97 * total,
        optimal=False,
        parameters={"local": "lazy-theta", "sequencer": "large", "cell": 5.0},
        statistics=PlanStatistics(
            sequencer=SequencerStats("large", history=tuple(float(h) for h in range(50, 0, -1)))
        ),
        unreachable=(Unreachable("w9999s", "inside a sealed space"),),
        cycle_time=CycleTime(4000.0, 1600.0, 400.0, 3200.0, 800.0),
        objective=Objective("length", "mm", total, 0.97 * total, False),
    )


def test_report_has_summary_table_and_offline_plotly(
    clamp_plan: Plan, clamp_scene: ClampScene
) -> None:
    text = report_html(clamp_plan, clamp_scene.workpiece)
    assert len(ROW.findall(text)) == len(clamp_plan.legs)
    for what in (
        "cycle time",
        "objective",
        "unreachable",
        "parameters",
        "approach 25.0",
        "min clearance (mm)",
        "approach and retract",
    ):
        assert what in text
    assert clamp_plan.cycle_time is not None
    assert f"{clamp_plan.cycle_time.total:.2f} s" in text
    assert text.count("plotly.js v") >= 1 and len(re.findall(r"<script[^>]*\ssrc=", text)) == 0
    assert not re.search(r"<link[^>]*href=\"https?:", text)


def _figure(text: str, fig_id: str) -> dict:
    """The plotly figure JSON embedded in the page as ``<script id=fig_id>``."""
    start = text.index(f'<script type="application/json" id="{fig_id}">')
    body = text[text.index(">", start) + 1 : text.index("</script>", start)]
    return json.loads(body.replace("<\\/", "</"))


def _values(v: object) -> np.ndarray:
    """A plotly data array: a list, or its typed-array form ``{"dtype", "bdata"}``."""
    if isinstance(v, dict):
        return np.frombuffer(base64.b64decode(v["bdata"]), dtype=v["dtype"])
    return np.asarray(v)


def test_written_report_names_joints_legs_length_and_sections(
    clamp_plan: Plan, clamp_scene: ClampScene, tmp_path: Path
) -> None:
    out = write_plan_html(clamp_plan, clamp_scene.workpiece, tmp_path / "r.html", "job <7> & co")
    assert out == tmp_path / "r.html" and [p.name for p in tmp_path.iterdir()] == ["r.html"]
    text = out.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    assert "<title>job &lt;7&gt; &amp; co</title>" in text
    assert "<h1>job &lt;7&gt; &amp; co</h1>" in text
    heads = ["<h2>Summary</h2>", "<h2>3D view</h2>", f"<h2>Legs ({len(clamp_plan.legs)})</h2>"]
    heads.append("<h2>Convergence</h2>")
    at = [text.index(h) for h in heads]
    assert at == sorted(at)
    total = f"{clamp_plan.total_length:.2f} mm"
    assert f"<tr><th>length</th><td>{total}</td></tr>" in text
    assert f"{len(clamp_plan.sequence)} welds, {total}" in text
    n = len(clamp_plan.sequence)
    assert f"<tr><th>route</th><td>{n} welds, {len(clamp_plan.legs)} legs" in text
    for k, leg in enumerate(clamp_plan.legs, start=1):  # every leg, in order, with its ends
        row = f"<td>{k}</td><td>{leg.from_id}</td><td>{leg.to_id}</td><td>{leg.length:.2f}</td>"
        assert row in text, row
    view = _figure(text, "fig-view")
    (joints,) = [t for t in view["data"] if t.get("name") == "weld joints"]
    order = {jid: k + 1 for k, jid in enumerate(clamp_plan.sequence)}
    assert sorted(joints["text"]) == sorted(f"{j} (#{k})" for j, k in order.items())
    names = {t.get("name") for t in view["data"]}
    assert {"torch path", "plate", "clamp", "start"} <= names
    seq = clamp_plan.statistics.sequencer
    has_history = seq is not None and len(seq.history) > 1
    assert ('<div id="convergence">' in text) == has_history
    assert ('id="convergence-note"' in text) == (not has_history)


def test_report_convergence_chart_from_the_history() -> None:
    p = big_plan(n=40, per_leg=3)
    text = report_html(p, None, convergence={"best": [3.0, 2.0, 1.0]})
    conv = _figure(text, "fig-convergence")
    assert [_values(t["y"]).tolist() for t in conv["data"]] == [[3.0, 2.0, 1.0]]
    assert 'id="convergence-note"' not in text
    # the sequence JSON carries the ids of the welds (up to 30 labels: here hover text only)
    (joints,) = [t for t in _figure(text, "fig-view")["data"] if t.get("name") == "weld joints"]
    assert "text" not in joints or joints["text"] is None
    assert len(joints["hovertext"]) == 40 and joints["hovertext"][0] == "w0000 (#1)"


def test_big_report_stays_small(tmp_path: Path) -> None:
    p = big_plan()
    out = write_plan_html(p, None, tmp_path / "plan.html")
    size = out.stat().st_size
    assert size < 25 * 2**20
    text = out.read_text()
    assert len(ROW.findall(text)) == len(p.legs)
    assert "1 joints not welded" in text and 'id="convergence"' in text


def test_decimate_keeps_corners_and_ends() -> None:
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 2, 0.01]], float)
    out = decimate(pts, tol=0.05)
    np.testing.assert_array_equal(out, pts[[0, 2, 4]])


def test_report_in_a_headless_browser(
    clamp_plan: Plan, clamp_scene: ClampScene, tmp_path: Path
) -> None:
    browser = require_browser()
    page = write_plan_html(clamp_plan, clamp_scene.workpiece, tmp_path / "plan.html")
    shot = tmp_path / "plan.png"
    seen = load(browser, page, tmp_path, screenshot=shot)
    assert seen.body("data-report") == "ready", (seen.body("data-report"), seen.console)
    assert seen.body("data-errors") == "0", seen.console
    assert not seen.uncaught(), seen.uncaught()
    assert len(ROW.findall(seen.dom)) == len(clamp_plan.legs)
    assert "js-plotly-plot" in seen.dom  # plotly drew into the view
    img = np.asarray(Image.open(shot).convert("RGB"))
    assert img.shape[0] > 500 and img.std() > 10
    n = colours(img)
    assert n > 200, n  # text, table and a shaded 3D view, not a blank page
    # the 3D view (below the summary) is drawn: many colours in its band
    band = img[int(0.35 * img.shape[0]) : int(0.7 * img.shape[0])]
    assert colours(band) > 100
