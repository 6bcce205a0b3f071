"""The report of a plan with a robot: the robot stepped through the route (issue 16, item 8).

The plan: the flange scene of tests/pipeline/test_arm_plan.py, the KR 210 placed by the
search, and joint-space legs filled in here (the rows linear between the welds' axes, as the
plan format defines ``axes_path``), so that the animation has legs to follow.
"""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tests.outputs.browser import load, require_browser
from tests.pipeline.scenes import quick_legs
from tests.pipeline.test_arm_plan import scene  # noqa: F401 (the module's fixture)

import weldpath
from weldpath.check.arm import frame_matrix
from weldpath.inputs import Workpiece, load_workpiece
from weldpath.inputs.robot import collision_meshes, load_robot
from weldpath.model.plan import Plan
from weldpath.outputs.html import report_html, write_plan_html
from weldpath.outputs.robot_view import LEG_STEPS, RobotAnimation, placed, robot_animation
from weldpath.pipeline import plan as plan_job
from weldpath.pipeline.arm import ArmParams
from weldpath.pipeline.config import PlanParams

ROWS = 9  #: rows of each leg's axes_path (7 inside, thinned to LEG_STEPS)


@pytest.fixture(scope="module")
def work(scene: Path) -> Workpiece:  # noqa: F811
    return load_workpiece([scene / "flange.stl"])


@pytest.fixture(scope="module")
def robot_plan(scene: Path, work: Workpiece) -> Plan:  # noqa: F811
    params = PlanParams(legs=quick_legs(), arm=ArmParams("kr210", base="auto"))
    p = plan_job(work, weldpath.read_joints(scene / "joints.csv"), params)
    axes = {q.id: q.axes for q in p.poses if q.axes is not None}
    legs = []
    for leg in p.legs:
        if leg.from_id in axes and leg.to_id in axes:
            t = np.linspace(0.0, 1.0, ROWS)[:, None]
            path = axes[leg.from_id] + t * (axes[leg.to_id] - axes[leg.from_id])
            leg = dataclasses.replace(leg, axes_path=path)
        legs.append(leg)
    return dataclasses.replace(p, legs=tuple(legs))


@pytest.fixture(scope="module")
def anim(robot_plan: Plan) -> RobotAnimation:
    a = robot_animation(robot_plan)
    assert a is not None
    return a


def _robot_data(text: str) -> dict:
    m = re.search(r'<script type="application/json" id="robot-data">(.*?)</script>', text, re.S)
    assert m is not None
    return json.loads(m.group(1).replace("<\\/", "</"))


def test_the_steps_follow_the_route(robot_plan: Plan, anim: RobotAnimation) -> None:
    p = robot_plan
    welds = len(p.sequence)
    legs = sum(1 for leg in p.legs if leg.axes_path is not None)
    assert welds == 5 and legs == welds - 1
    assert len(anim.labels) == 2 + welds + legs * min(LEG_STEPS, ROWS - 2)
    assert anim.labels[0] == anim.labels[-1] == "home"
    assert [s for s in anim.labels if "->" not in s][1:-1] == list(p.sequence)
    assert p.robot is not None and p.robot.home is not None
    assert np.allclose(anim.axes[0], p.robot.home)
    poses = {q.id: q for q in p.poses}
    for k, label in enumerate(anim.labels):
        if label in poses:
            want = poses[label].axes
            assert want is not None and np.allclose(anim.axes[k], want)


def test_the_link_frames_are_the_urdfs_forward_kinematics(
    robot_plan: Plan, anim: RobotAnimation
) -> None:
    r = robot_plan.robot
    assert r is not None
    model = load_robot(r.urdf.path)
    base, tool = frame_matrix(r.base), frame_matrix(r.tool)
    assert anim.parts == (model.base_link, *model.links, "tool")
    for k, q in enumerate(np.radians(anim.axes)):
        frames = base @ model.joint_frames(q)
        assert np.allclose(anim.frames[k, 0], base)
        np.testing.assert_allclose(anim.frames[k, 1:7], frames[:6], atol=1e-9)
        tcp = anim.frames[k, 7] @ np.array([0, 0, np.linalg.norm(tool[:3, 3]), 1.0])
        np.testing.assert_allclose(tcp, (frames[6] @ tool)[:, 3], atol=1e-9)
    # at each weld step the TCP is at the weld
    poses = {q.id: q for q in robot_plan.poses}
    for k, label in enumerate(anim.labels):
        if label in poses:
            at = base @ model.fk(np.radians(anim.axes[k])) @ tool
            np.testing.assert_allclose(at[:3, 3], poses[label].position, atol=1e-6)
    meshes = collision_meshes(model)
    link = model.links[2]
    np.testing.assert_allclose(anim.vertices[3], meshes[link].vertices)


def test_the_report_holds_the_animation(
    robot_plan: Plan, work: Workpiece, anim: RobotAnimation
) -> None:
    text = report_html(robot_plan, work)
    data = _robot_data(text)
    assert len(data["frames"]) == len(data["labels"]) == len(anim.labels)
    assert f'max="{len(anim.labels) - 1}"' in text and 'id="robot-play"' in text
    # the stored frames, applied to the stored meshes, put the links where FK does
    for k in (0, len(anim.labels) // 2, len(anim.labels) - 1):
        t = np.array(data["frames"][k]).reshape(-1, 3, 4)
        for part in (1, 6, 7):
            v = np.array(data["parts"][part]["v"]).reshape(-1, 3)
            got = v @ t[part, :, :3].T + t[part, :, 3]
            np.testing.assert_allclose(got, placed(anim, k, part), atol=0.1)
    # the view's last two traces are the robot at the first step (home)
    m = re.search(r'<script type="application/json" id="fig-view">(.*?)</script>', text, re.S)
    assert m is not None
    traces = json.loads(m.group(1).replace("<\\/", "</"))["data"]
    arm, tool = traces[-2], traces[-1]
    assert arm["name"].startswith("robot arm") and tool["name"].startswith("robot tool")
    first = np.concatenate([placed(anim, 0, k) for k in range(7)])
    np.testing.assert_allclose(np.array(arm["x"]), first[:, 0], atol=1e-6)
    assert len(text.encode()) < 5.5 * 2**20  # plotly.js (~4.6 MB) and a small animation


def test_a_report_without_a_robot_has_no_animation(robot_plan: Plan, work: Workpiece) -> None:
    poses = robot_plan.poses
    bare = dataclasses.replace(
        robot_plan,
        robot=None,
        poses=tuple(dataclasses.replace(q, axes=None, configuration=None) for q in poses),
        legs=tuple(dataclasses.replace(leg, axes_path=None) for leg in robot_plan.legs),
    )
    assert robot_animation(bare) is None
    text = report_html(bare, work)
    assert "robot-data" not in text and "robot-step" not in text and "robot arm" not in text
    # and the same plan with the robot differs only by the robot's block and traces
    with_robot = report_html(robot_plan, work)
    assert len(with_robot) > len(text)


def test_the_scripts_step_the_robot_in_node(
    robot_plan: Plan, work: Workpiece, anim: RobotAnimation, tmp_path: Path
) -> None:
    """The page's own robot script, run with stand-ins for the DOM and plotly: opened
    without a step it shows step 0 as drawn, opened at a step (``#robot=1``) it shows that
    one, each step restyles the two traces to the frames' vertices, and Play steps to the
    end."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node not installed")
    text = report_html(robot_plan, work)
    script = re.search(r"<script>(window\.__weldpath\.afterView=.*?)</script>", text, re.S)
    assert script is not None
    data = re.search(r'(<script type="application/json" id="robot-data">.*?</script>)', text, re.S)
    assert data is not None
    raw = data.group(1).split(">", 1)[1].rsplit("<", 1)[0]
    k = len(anim.labels) // 2

    def page(hash_: str) -> str:
        """The stand-ins, the script, and the view drawn, at ``location.hash``."""
        return f"""
var raw={json.dumps(raw)};
function el(){{return {{value:0,textContent:'',on:{{}},
addEventListener:function(e,f){{this.on[e]=f}},dataset:{{}}}}}}
var els={{'robot-data':{{textContent:raw}},'robot-step':el(),'robot-label':el(),
'robot-play':el(),'view3d':{{data:[1,2,3,4]}}}};
var calls=[];
global.document={{getElementById:function(i){{return els[i]}},body:{{dataset:{{}}}}}};
global.window={{__weldpath:{{}}}};
global.location={{hash:{json.dumps(hash_)}}};
global.Plotly={{restyle:function(gd,u,t){{calls.push([u,t]);return Promise.resolve()}}}};
{script.group(1)}
window.__weldpath.afterView();
"""

    def run(name: str, js: str) -> Any:
        """What the script ``js`` (written to ``name``) prints, parsed."""
        path = tmp_path / name
        path.write_text(js)
        done = subprocess.run([node, str(path)], capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)

    # opened without a step: step 0, the traces as written (nothing restyled)
    opened = run(
        "robot0.js",
        page("")
        + "console.log(JSON.stringify({first:document.body.dataset.robotStep,"
        + "calls:calls.length,label:els['robot-label'].textContent}))",
    )
    assert opened == {
        "first": 0,
        "calls": 0,
        "label": f"1 / {len(anim.labels)}: {anim.labels[0]}",
    }
    js = (
        page("#robot=1")
        + f"""
// a virtual clock: the page's 100 ms Play ticks (and the waits below) run at once, in the
// order of their times, each after the promises the one before started (as in a browser)
var realTimeout=setTimeout,now=0,queue=[],seq=0;
Date.now=function(){{return now}};
global.setTimeout=function(f,ms){{queue.push([now+(ms||0),seq++,f])}};
function pump(){{if(!queue.length){{return}}
queue.sort(function(a,b){{return a[0]-b[0]||a[1]-b[1]}});
var e=queue.shift();now=Math.max(now,e[0]);e[2]();realTimeout(pump,0)}}
var first=document.body.dataset.robotStep;
window.__weldpath.robot({k});
var last=calls[calls.length-1],before=calls.length;
els['robot-play'].on.click();  // play from step {k} to the end
function report(){{
console.log(JSON.stringify({{n:document.body.dataset.robotSteps,t:last[1],first:first,
x:last[0].x[0],z:last[0].z[1],label:els['robot-label'].textContent,
played:calls.length-before,end:document.body.dataset.robotStep,
button:els['robot-play'].textContent}}))}}
// once Play has stopped by itself, five more of its 100 ms ticks (a step after the stop
// would be counted), else at twice the whole play's length
var deadline=Date.now()+{200 * len(anim.labels)};
(function wait(){{
if(els['robot-play'].textContent==='Play'&&calls.length>before){{setTimeout(report,500);return}}
if(Date.now()>deadline){{report();return}}
setTimeout(wait,20)}})();
realTimeout(pump,0);
"""
    )
    got = run("robot.js", js)
    assert got["n"] == len(anim.labels) and got["t"] == [2, 3]
    assert got["first"] == 1  # plan.html#robot=1 opens at step 1
    arm = np.concatenate([placed(anim, k, m) for m in range(7)])
    np.testing.assert_allclose(got["x"], arm[:, 0], atol=0.1)
    np.testing.assert_allclose(got["z"], placed(anim, k, 7)[:, 2], atol=0.1)
    n = len(anim.labels)
    assert got["played"] == n - 1 - k and got["end"] == n - 1 and got["button"] == "Play"
    assert got["label"] == f"{n} / {n}: home"


def test_the_robot_report_in_a_headless_browser(
    robot_plan: Plan, work: Workpiece, anim: RobotAnimation, tmp_path: Path
) -> None:
    """The page loads without errors, opened at a step (plan.html#robot=k): the body, the
    slider's label and the step say so (opened without a step it shows step 0: the node test
    above, which runs the same script)."""
    browser = require_browser()
    page = write_plan_html(robot_plan, work, tmp_path / "plan.html")
    k = len(anim.labels) // 2
    seen = load(browser, page, tmp_path, fragment=f"#robot={k}")
    assert seen.body("data-report") == "ready", (seen.body("data-report"), seen.console)
    assert seen.body("data-errors") == "0", seen.console
    assert not seen.uncaught(), seen.uncaught()
    assert seen.body("data-robot-steps") == str(len(anim.labels))
    assert seen.body("data-robot-step") == str(k)
    assert f"{k + 1} / {len(anim.labels)}: {anim.labels[k]}".replace(">", "&gt;") in seen.dom
