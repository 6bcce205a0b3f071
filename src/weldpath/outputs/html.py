"""``plan.html``: one self-contained report of a plan that a person opens, offline.

The page has, top to bottom:

* a **summary**: route length, cycle time (legs, approach and retract, weld, gun), the
  objective with its lower bound and the gap to it, joints welded and the unreachable ones
  with their reasons, and the parameters the plan was made with;
* the **3D view** (plotly): part and clamps as shaded meshes, the torch path as one line
  coloured along the route, the approach moves, the weld joints (ids and visiting order on
  hover), virtual joints, start, home and the unreachable joints; with a robot in the plan,
  the robot (its links' simplified collision meshes and the gun or torch) with a slider and
  a play button that step it through the route: home, each weld's axes, the legs'
  ``axes_path`` (:mod:`weldpath.outputs.robot_view`);
* a **per-leg table**: from, to, length, time, planner, minimum clearance;
* the **convergence chart**: the sequencer's best route per iteration (or the series the
  caller passes, e.g. the demo's PSO run), or a note when the sequencer has no history.

plotly.js is embedded once in the file (no network needed). Figures are stored as JSON with
binary (base64) float32 arrays; for big plans the path is decimated (collinear points and
points closer than a fraction of a millimetre are dropped, never a leg's ends), joints lose
their text labels (ids stay on hover), and the table is plain HTML, so a 4000-weld plan stays
a few MB. The page records its own state for tests and measurements on ``<body>``:
``data-report="ready"`` once every chart is drawn (``"error"`` otherwise), ``data-errors``
(JavaScript errors and ``console.error`` calls), ``data-load-ms`` (time from navigation start
to ready).
"""

from __future__ import annotations

import html
import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from weldpath.inputs import Workpiece
from weldpath.model.plan import Plan
from weldpath.model.summary import PlanSummary
from weldpath.outputs.atomic import atomic_write_text

log = logging.getLogger(__name__)

MESH_COLOURS = ("#b9c0c8", "#e0a458", "#8fbf8f", "#c49bd6", "#9fc5e8", "#f4cccc")
UNREACHABLE_COLOUR = "#ff7f0e"  #: joints skipped as unreachable
#: Joints above which the 3D view shows ids on hover only. Text in a WebGL scene is drawn
#: glyph by glyph: in headless Chromium with software WebGL, 120 labels added 3 s to the
#: opening of a 4,000-weld report (6.4 s -> 3.4 s without them).
LABEL_MAX = 30
UNREACHABLE_SHOWN = 50  #: unreachable joints listed by id in the summary
PATH_TOL = 0.05  #: mm, path decimation: points off the straight line by less are dropped


def torch_side_eye(positions: np.ndarray, virtual: np.ndarray) -> dict[str, float]:
    """Camera position looking at the part from the side the torch works from (the mean
    joint-to-virtual-joint direction), raised a little, so the path is not hidden behind it."""
    d = (virtual - positions).mean(axis=0) if len(positions) else np.zeros(3)
    n = float(np.linalg.norm(d[:2]))
    if n < 1e-9:
        return {"x": -1.25, "y": -1.25, "z": 1.1}
    # horizontal part of the torch side, turned 30 degrees for depth, and lifted
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    hx, hy = d[0] / n, d[1] / n
    hx, hy = c * hx - s * hy, s * hx + c * hy
    return {"x": 1.7 * hx, "y": 1.7 * hy, "z": 0.9}


def decimate(points: np.ndarray, tol: float = PATH_TOL) -> np.ndarray:
    """``points`` (k, 3) without the interior points that lie within ``tol`` mm of the segment
    joining their neighbours (kept: the ends and every real corner)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) < 3:
        return pts
    a, b, c = pts[:-2], pts[1:-1], pts[2:]
    ac = c - a
    length2 = np.maximum((ac * ac).sum(axis=1), 1e-30)
    t = np.clip(((b - a) * ac).sum(axis=1) / length2, 0.0, 1.0)
    off = np.linalg.norm(a + t[:, None] * ac - b, axis=1)
    keep = np.concatenate([[True], off > tol, [True]])
    return pts[keep]


def route_path(plan: Plan) -> np.ndarray:
    """(k, 3) the torch path along the legs, decimated leg by leg (a leg's ends kept)."""
    if not plan.legs:
        return np.empty((0, 3))
    parts = [decimate(plan.legs[0].waypoints)]
    parts += [decimate(leg.waypoints)[1:] for leg in plan.legs[1:]]
    return np.concatenate(parts)


# -- figures -------------------------------------------------------------------------------


def _f32(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32)


#: Welds the report draws the gun at (evenly along the route), at most.
GUN_DRAWN = 6


def gun_traces(plan: Plan) -> list[Any]:
    """The gun drawn at up to :data:`GUN_DRAWN` welds along the route (its chosen poses)."""
    import plotly.graph_objects as go

    g = plan.gun
    if g is None or not plan.sequence:
        return []
    gun = g.gun
    if gun is None:
        from weldpath.errors import WeldpathError
        from weldpath.inputs.gun import load_gun

        try:
            gun = load_gun(g.toml.path)
        except WeldpathError:
            return []
    poses = {p.id: p for p in plan.poses}
    picks = [plan.sequence[int(k)] for k in np.linspace(0, len(plan.sequence) - 1, GUN_DRAWN)]
    shown = [j for j in dict.fromkeys(picks) if j in poses]
    from weldpath.inputs.gun.model import matrix_of_quaternion

    local = gun.in_tcp_frame()
    verts, inverse = np.unique(np.round(local.reshape(-1, 3), 4), axis=0, return_inverse=True)
    faces = inverse.reshape(-1, 3).astype(np.int32)
    out = []
    for k, jid in enumerate(shown):
        p = poses[jid]
        r = matrix_of_quaternion(p.quaternion)
        v = verts @ r.T + p.position
        out.append(
            go.Mesh3d(
                x=_f32(v[:, 0]),
                y=_f32(v[:, 1]),
                z=_f32(v[:, 2]),
                i=faces[:, 0],
                j=faces[:, 1],
                k=faces[:, 2],
                color="#ff7f0e",
                opacity=0.8,
                flatshading=True,
                name=f"{g.name} at its welds ({len(shown)} shown)",
                legendgroup="gun",
                showlegend=k == 0,
                hovertext=f"{g.name} at {jid}",
                hoverinfo="text",
            )
        )
    return out


def view_figure(plan: Plan, workpiece: Workpiece | None, title: str, robot: Any = None) -> Any:
    """The plotly 3D figure of ``plan`` (see the module docstring); ``robot``: a
    :class:`~weldpath.outputs.robot_view.RobotAnimation`, whose two meshes come last."""
    import plotly.graph_objects as go

    traces = []
    if workpiece is not None:
        for k, src in enumerate(workpiece.sources):
            tri = workpiece.triangles[workpiece.mesh_index == k].reshape(-1, 3)
            verts, inverse = np.unique(np.round(tri, 4), axis=0, return_inverse=True)
            faces = inverse.reshape(-1, 3).astype(np.int32)
            traces.append(
                go.Mesh3d(
                    x=_f32(verts[:, 0]),
                    y=_f32(verts[:, 1]),
                    z=_f32(verts[:, 2]),
                    i=faces[:, 0],
                    j=faces[:, 1],
                    k=faces[:, 2],
                    color=MESH_COLOURS[k % len(MESH_COLOURS)],
                    opacity=0.55,
                    flatshading=True,
                    name=Path(str(src.path)).stem,
                    showlegend=True,
                    hoverinfo="name",
                )
            )
    pts = route_path(plan)
    if len(pts):
        along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        traces.append(
            go.Scatter3d(
                x=_f32(pts[:, 0]),
                y=_f32(pts[:, 1]),
                z=_f32(pts[:, 2]),
                mode="lines",
                name="torch path",
                line={"width": 5, "color": _f32(along), "colorscale": "Plasma"},
                hovertemplate="%{x:.1f}, %{y:.1f}, %{z:.1f} mm<extra>path</extra>",
            )
        )
    order = {jid: k + 1 for k, jid in enumerate(plan.sequence)}
    reasons = {u.id: u.reason for u in plan.unreachable}
    welded = [j for j in plan.joints if j.id not in reasons and j.virtual is not None]
    pos = np.array([j.position for j in welded]).reshape(-1, 3)
    virt = np.array([j.virtual for j in welded]).reshape(-1, 3)
    moves = [j for j in welded if j.approach is not None]
    if moves:
        seg = np.full((3 * len(moves), 3), np.nan)
        seg[0::3] = [j.approach for j in moves]
        seg[1::3] = [j.position for j in moves]
        traces.append(
            go.Scatter3d(
                x=_f32(seg[:, 0]),
                y=_f32(seg[:, 1]),
                z=_f32(seg[:, 2]),
                mode="lines",
                name="approach and retract",
                line={"width": 3, "color": "#1f77b4"},
                connectgaps=False,
                hoverinfo="skip",
            )
        )
    labels = [f"{j.id} (#{order.get(j.id, '?')})" for j in welded]
    big = len(welded) > LABEL_MAX
    marker: dict[str, Any] = {"size": 2.5 if big else 4, "color": "#d62728"}
    name = "weld joints"
    if plan.gun is not None:  # every weld coloured by how much of the turn the gun has free
        free = {w.id: w.free_degrees for w in plan.gun.welds}
        marker = {
            "size": 3.5 if big else 5,
            "color": [free.get(j.id, 0.0) for j in welded],
            "colorscale": "Viridis",
            "cmin": 0.0,
            "cmax": 360.0,
            "colorbar": {"title": "free turn (deg)", "len": 0.5},
        }
        labels = [
            f"{lab}: gun free over {free.get(j.id, 0.0):.0f} deg" for lab, j in zip(labels, welded)
        ]
        name = f"weld joints (colour: the {plan.gun.name}'s free rotation range)"
    traces.append(
        go.Scatter3d(
            x=_f32(pos[:, 0]),
            y=_f32(pos[:, 1]),
            z=_f32(pos[:, 2]),
            mode="markers" if big else "markers+text",
            name=name,
            text=None if big else [lab.split(":")[0] for lab in labels],
            textposition="top center",
            textfont={"size": 11, "color": "#7a0000"},
            marker=marker,
            hovertext=labels,
            hoverinfo="text",
        )
    )
    traces += gun_traces(plan)
    traces.append(
        go.Scatter3d(
            x=_f32(virt[:, 0]),
            y=_f32(virt[:, 1]),
            z=_f32(virt[:, 2]),
            mode="markers",
            name="virtual joints",
            marker={"size": 2.5, "color": "#111111", "symbol": "diamond"},
            visible="legendonly",
        )
    )
    skipped = [j for j in plan.joints if j.id in reasons]
    if skipped:
        up = np.array([j.position for j in skipped]).reshape(-1, 3)
        text = [f"{j.id}: unreachable, {reasons[j.id]}" for j in skipped]
        few = len(skipped) <= LABEL_MAX
        traces.append(
            go.Scatter3d(
                x=_f32(up[:, 0]),
                y=_f32(up[:, 1]),
                z=_f32(up[:, 2]),
                mode="markers+text" if few else "markers",
                name=f"unreachable joints ({len(skipped)}, not welded)",
                text=[j.id for j in skipped] if few else None,
                textposition="top center",
                textfont={"size": 11, "color": UNREACHABLE_COLOUR},
                marker={"size": 6 if few else 3, "color": UNREACHABLE_COLOUR, "symbol": "x"},
                hovertext=text,
                hoverinfo="text",
            )
        )
    first = plan.joint(plan.sequence[0]).stop if plan.sequence else None
    if first is not None:
        traces.append(
            go.Scatter3d(
                x=[first[0]],
                y=[first[1]],
                z=[first[2]],
                mode="markers",
                name="start",
                marker={"size": 8, "color": "#2ca02c", "symbol": "diamond"},
            )
        )
    if plan.home is not None:
        h = plan.home
        traces.append(
            go.Scatter3d(
                x=[h[0]],
                y=[h[1]],
                z=[h[2]],
                mode="markers",
                name="home",
                marker={"size": 7, "color": "black", "symbol": "square"},
            )
        )
    if robot is not None:
        from weldpath.outputs.robot_view import robot_traces

        traces += robot_traces(robot)
    fig = go.Figure(traces)
    fig.update_layout(
        title=title,
        uirevision="keep",
        scene={
            "aspectmode": "data",
            "xaxis_title": "X (mm)",
            "yaxis_title": "Y (mm)",
            "zaxis_title": "Z (mm)",
            "camera": {"eye": torch_side_eye(pos, virt)},
        },
        legend={"itemsizing": "constant"},
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
    )
    return fig


def convergence_series(plan: Plan) -> dict[str, list[float]]:
    """The plan's own sequencer history (best route per iteration), if it has one."""
    seq = plan.statistics.sequencer
    if seq is None:
        return {}
    history = [float(h) for h in seq.history if h is not None]
    if len(history) < 2:
        return {}
    return {f"{seq.name or 'sequencer'}: best route": history}


def convergence_figure(series: Mapping[str, Sequence[float]], unit: str) -> Any:
    """A plotly line chart of each series (best value per iteration)."""
    import plotly.graph_objects as go

    fig = go.Figure(
        [
            go.Scatter(
                x=np.arange(1, len(v) + 1),
                y=np.asarray(v, dtype=np.float64),
                mode="lines",
                name=name,
            )
            for name, v in series.items()
        ]
    )
    label = "leg motion time (s)" if unit == "s" else "route length (mm)"
    fig.update_layout(
        xaxis_title="iteration",
        yaxis_title=label,
        height=360,
        margin={"l": 60, "r": 20, "t": 20, "b": 50},
        legend={"orientation": "h", "y": 1.1},
    )
    return fig


# -- HTML ----------------------------------------------------------------------------------


def _num(v: Any, fmt: str, unit: str = "") -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return f"{v:{fmt}}{unit}"


def _rows(pairs: Sequence[tuple[str, str]]) -> str:
    return "\n".join(f"<tr><th>{html.escape(k)}</th><td>{v}</td></tr>" for k, v in pairs)


def summary_rows(plan: Plan) -> list[tuple[str, str]]:
    """(label, HTML value) rows of the summary table."""
    e = html.escape
    s = PlanSummary.of(plan)
    rows: list[tuple[str, str]] = []
    rows.append(
        (
            "route",
            f"{s.welded} welds, {s.legs_in_route} legs"
            + (", closed tour" if s.closed else "")
            + (", from and back to home" if s.home is not None else ""),
        )
    )
    rows.append(("length", _num(s.total_length, ".2f", " mm")))
    c = s.cycle_time
    if c is not None:
        rows.append(
            (
                "cycle time",
                f"<b>{c.total:.2f} s</b>: legs {c.legs:.2f} s, approach and "
                f"retract {c.approach:.2f} s, weld {c.weld:.2f} s, gun {c.gun:.2f} s",
            )
        )
    o = s.objective
    if o is not None:
        unit = o.unit
        fmt = ".3f" if unit == "s" else ".2f"
        what = "leg motion time" if o.name == "time" else "route length"
        if o.optimal:
            bound = "proven optimal for these legs (gap 0 %)"
        elif o.gap is not None:
            bound = (
                f"lower bound {_num(o.lower_bound, fmt, ' ' + unit)}, "
                f"<b>gap {100 * o.gap:.2f} %</b> to the bound"
            )
        else:
            bound = "no lower bound"
        rows.append(
            ("objective", f"{e(o.name)} ({what}): {_num(o.total, fmt, ' ' + unit)}; " + bound)
        )
        if o.name == "time" and c is not None and o.lower_bound is not None:
            rows.append(
                (
                    "cycle time bound",
                    f"{o.lower_bound + c.total - c.legs:.2f} s (no order of these legs is faster)",
                )
            )
    elif s.lower_bound is not None:
        gap = s.gap
        rows.append(
            (
                "lower bound",
                f"{s.lower_bound:.2f} mm" + ("" if gap is None else f", gap {100 * gap:.2f} %"),
            )
        )
    if s.unreachable:
        listed = ", ".join(f"{e(u.id)} ({e(u.reason)})" for u in s.unreachable[:UNREACHABLE_SHOWN])
        more = len(s.unreachable) - UNREACHABLE_SHOWN
        rows.append(
            (
                "unreachable",
                f"<b>{len(s.unreachable)} joints not welded</b>: "
                + listed
                + (f" ... and {more} more" if more > 0 else ""),
            )
        )
    else:
        rows.append(("unreachable", "none: every joint is welded"))
    if s.gun is not None:
        g = s.gun
        state = (
            f"<b>{g.legs_unproven} legs not proven clear</b> (no robot program is written)"
            if g.legs_unproven
            else "every leg proven clear"
        )
        rows.append(("gun", f"{e(g.line())}; {state}"))
    if s.leg_stats:
        n = s.legs
        rows.append(
            ("legs found", f"{n.straight} straight, {n.planned} planned, {n.cached} from cache")
        )
    pr = plan.parameters
    keys = (
        "local",
        "sequencer",
        "objective",
        "approach",
        "cell",
        "clearance",
        "rule",
        "seed",
        "straight_first",
    )
    par = ", ".join(f"{k} {e(str(pr[k]))}" for k in keys if k in pr and pr[k] is not None)
    robot = pr.get("config", {}).get("robot", {}) if isinstance(pr.get("config"), dict) else {}
    if robot:
        par += "; robot " + ", ".join(
            f"{k} {e(str(robot[k]))}"
            for k in ("speed", "accel", "jerk", "blend", "weld")
            if robot.get(k) is not None
        )
    rows.append(("parameters", par or "–"))
    if plan.meshes:
        rows.append(("meshes", ", ".join(e(Path(m.path).name) for m in plan.meshes)))
    if s.times:
        rows.append(("run time", ", ".join(f"{e(k)} {v:.2f} s" for k, v in s.times.items())))
    return rows


def leg_table(plan: Plan) -> str:
    """The per-leg table body: one ``<tr class="leg">`` per leg."""
    e = html.escape
    out = []
    for k, leg in enumerate(plan.legs, start=1):
        cls = "leg" if leg.planner == "straight" else "leg planned"
        out.append(
            f'<tr class="{cls}"><td>{k}</td><td>{e(leg.from_id)}</td>'
            f"<td>{e(leg.to_id)}</td><td>{leg.length:.2f}</td>"
            f"<td>{_num(leg.time_s, '.3f')}</td><td>{e(leg.planner)}</td>"
            f"<td>{_num(leg.min_clearance, '.2f')}</td></tr>"
        )
    return "\n".join(out)


_STYLE = """
body{font:14px/1.4 system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0 auto;
 max-width:1400px;padding:0 16px 40px;color:#222}
h1{font-size:22px;margin:16px 0 4px}h2{font-size:17px;margin:24px 0 8px}
table{border-collapse:collapse}td,th{padding:3px 8px;text-align:left;vertical-align:top}
table.summary th{color:#555;font-weight:600;white-space:nowrap}
table.legs{font-variant-numeric:tabular-nums}
table.legs thead th{position:sticky;top:0;background:#eef1f4;border-bottom:1px solid #bbb}
table.legs td:nth-child(n+4):not(:nth-child(6)){text-align:right}
table.legs tr:nth-child(even){background:#f7f8f9}table.legs tr.planned td:nth-child(6){color:#a40}
#view3d{height:72vh;min-height:480px;max-height:760px;border:1px solid #ddd}
.scroll{max-height:min(60vh,520px);overflow:auto;border:1px solid #ddd;display:inline-block}
.note{color:#666}
"""

_HOOK = """window.__weldpath={errors:[],t0:performance.now()};
window.addEventListener('error',function(e){window.__weldpath.errors.push(String(e.message))});
(function(){var ce=console.error;console.error=function(){
window.__weldpath.errors.push(Array.prototype.join.call(arguments,' '));
return ce.apply(console,arguments)}})();"""

_BOOT = """(function(){
function fig(id){return JSON.parse(document.getElementById(id).textContent)}
var b=document.body,jobs=[];
function done(state){b.dataset.report=state;b.dataset.errors=window.__weldpath.errors.length;
b.dataset.loadMs=Math.round(performance.now())}
try{
var v=fig('fig-view');jobs.push(Plotly.newPlot('view3d',v.data,v.layout,{responsive:true}));
if(window.__weldpath.afterView){jobs.push(jobs[0].then(window.__weldpath.afterView))}
var c=document.getElementById('fig-convergence');
if(c){var f=fig('fig-convergence');
jobs.push(Plotly.newPlot('convergence',f.data,f.layout,{responsive:true}))}
Promise.all(jobs).then(function(){requestAnimationFrame(function(){done(
window.__weldpath.errors.length?'error':'ready')})},function(e){
window.__weldpath.errors.push(String(e));done('error')});
}catch(e){window.__weldpath.errors.push(String(e));done('error')}
})();"""


#: The robot's slider and play button (only in reports of plans with a robot): moves the
#: last two traces of the view by the frames in ``#robot-data`` (robot_view.to_json). The
#: page opens at step k with ``plan.html#robot=k`` (a link to one step); at step 0 the
#: traces are drawn as written (no second drawing of the scene).
_ROBOT = """window.__weldpath.afterView=function(){
var R=JSON.parse(document.getElementById('robot-data').textContent);
var gd=document.getElementById('view3d'),b=document.body,n=R.frames.length;
var s=document.getElementById('robot-step'),lab=document.getElementById('robot-label');
var btn=document.getElementById('robot-play'),playing=false,k=0;
var ti=[gd.data.length-2,gd.data.length-1];
function show(k,drawn){var T=R.frames[k],X=[[],[]],Y=[[],[]],Z=[[],[]];
s.value=k;lab.textContent=(k+1)+' / '+n+': '+R.labels[k];b.dataset.robotStep=k;
if(drawn){return Promise.resolve(gd)}
R.parts.forEach(function(p,m){var g=m===R.tool?1:0,o=12*m,v=p.v;
for(var a=0;a<v.length;a+=3){var x=v[a],y=v[a+1],z=v[a+2];
X[g].push(T[o]*x+T[o+1]*y+T[o+2]*z+T[o+3]);Y[g].push(T[o+4]*x+T[o+5]*y+T[o+6]*z+T[o+7]);
Z[g].push(T[o+8]*x+T[o+9]*y+T[o+10]*z+T[o+11])}});
return Plotly.restyle(gd,{x:X,y:Y,z:Z},ti)}
function stop(){playing=false;btn.textContent='Play'}
function tick(){if(!playing){return}k+=1;if(k>=n){stop();return}
show(k).then(function(){setTimeout(tick,100)})}
s.addEventListener('input',function(){stop();show(+s.value)});
btn.addEventListener('click',function(){if(playing){stop();return}
playing=true;btn.textContent='Pause';k=+s.value>=n-1?-1:+s.value;tick()});
var h=/robot=(\\d+)/.exec(location.hash||'');
b.dataset.robotSteps=n;window.__weldpath.robot=show;
var k0=h?Math.min(+h[1],n-1):0;return show(k0,k0===0)};"""


def robot_block(anim: Any) -> str:
    """The slider, play button and data of the robot animation (``anim``:
    :class:`~weldpath.outputs.robot_view.RobotAnimation`)."""
    import json

    n = len(anim.labels)
    data = json.dumps(anim.to_json(), separators=(",", ":")).replace("</", "<\\/")
    return (
        "<style>#robot-controls{margin:6px 0}"
        "#robot-step{width:min(70%,800px);vertical-align:middle}</style>"
        '<div id="robot-controls"><button id="robot-play" type="button">Play</button> '
        f'<input id="robot-step" type="range" min="0" max="{n - 1}" step="1" value="0"> '
        f'<span id="robot-label">1 / {n}: {html.escape(anim.labels[0])}</span> '
        '<span class="note">the robot along the route: home, welds and the legs\' joint '
        "paths</span></div>"
        f'<script type="application/json" id="robot-data">{data}</script>'
        f"<script>{_ROBOT}</script>"
    )


def _json_script(fig_id: str, fig: Any) -> str:
    """A figure as an inert JSON ``<script>`` block (``</`` escaped)."""
    import plotly.io as pio

    text = pio.to_json(fig, validate=False, pretty=False, engine="json")
    return (
        f'<script type="application/json" id="{fig_id}">' + text.replace("</", "<\\/") + "</script>"
    )


def report_html(
    plan: Plan,
    workpiece: Workpiece | None,
    title: str = "weldpath plan",
    convergence: Mapping[str, Sequence[float]] | None = None,
) -> str:
    """The report page of ``plan`` as one string (see the module docstring)."""
    from plotly.offline import get_plotlyjs

    e = html.escape
    unit = plan.objective.unit if plan.objective is not None else "mm"
    length = f"{plan.total_length:.2f} mm"
    cycle = f", cycle time {plan.cycle_time.total:.2f} s" if plan.cycle_time else ""
    from weldpath.outputs.robot_view import robot_animation

    anim = robot_animation(plan)
    view = view_figure(plan, workpiece, f"{len(plan.sequence)} welds, {length}{cycle}", anim)
    series = dict(convergence) if convergence else convergence_series(plan)
    if series:
        conv_block = '<div id="convergence"></div>' + _json_script(
            "fig-convergence", convergence_figure(series, unit)
        )
    else:
        seq = plan.statistics.sequencer
        name = seq.name if seq is not None and seq.name else "the sequencer"
        conv_block = (
            f'<p class="note" id="convergence-note">{e(str(name))} has no iteration '
            "history (an exact or constructive sequencer): nothing to converge. "
            "The summary gives the gap to the lower bound.</p>"
        )
    heads = "".join(
        f"<th>{h}</th>"
        for h in ("#", "from", "to", "length (mm)", "time (s)", "planner", "min clearance (mm)")
    )
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{e(title)}</title>",
        f"<script>{_HOOK}</script>",
        f"<style>{_STYLE}</style>",
        f'<script type="text/javascript">{get_plotlyjs()}</script>',
        '</head><body data-report="loading">',
        f"<h1>{e(title)}</h1>",
        f'<p class="note">{len(plan.sequence)} welds, {length}{cycle}. Written by weldpath; '
        "works offline (plotly.js is in this file).</p>",
        '<h2>Summary</h2><table class="summary" id="summary">',
        _rows(summary_rows(plan)),
        "</table>",
        '<h2>3D view</h2><div id="view3d"></div>',
        *([robot_block(anim)] if anim is not None else []),
        _json_script("fig-view", view),
        f"<h2>Legs ({len(plan.legs)})</h2>",
        '<div class="scroll"><table class="legs" id="legs"><thead><tr>',
        heads,
        "</tr></thead><tbody>",
        leg_table(plan),
        "</tbody></table></div>",
        "<h2>Convergence</h2>",
        conv_block,
        f"<script>{_BOOT}</script>",
        "</body></html>",
    ]
    return "\n".join(parts) + "\n"


def write_plan_html(
    plan: Plan,
    workpiece: Workpiece | None,
    path: str | os.PathLike[str],
    title: str = "weldpath plan",
    convergence: Mapping[str, Sequence[float]] | None = None,
) -> Path:
    """Write the report of ``plan`` to ``path`` atomically (about 5 MB: plotly.js is
    embedded). ``convergence``: series to chart instead of the plan's own history."""
    text = report_html(plan, workpiece, title, convergence)
    dest = atomic_write_text(Path(path), text)
    log.info("report %s: %.1f MB", dest, len(text.encode("utf-8")) / 2**20)
    return Path(dest)
