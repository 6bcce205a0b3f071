"""Fuzzing: generated joint files (CSV, JSON), configuration files, plan files for ``check``
and mutated meshes. The property: exit 0, or exit 2 (1 for a plan that fails its check) with
a message, never a traceback, and nothing half-written.

In process (``weldpath.cli.main.main``) for speed. The ``ci`` profile runs a few hundred
cases in all; ``WELDPATH_FUZZ_EXAMPLES=N`` runs N per test."""

from __future__ import annotations

import hashlib
import json
import os
import re
import string
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tests.cli.helpers import run_cli

settings.register_profile(
    "weldpath-fuzz",
    max_examples=int(os.environ.get("WELDPATH_FUZZ_EXAMPLES", "60")),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    derandomize=True,
)
FUZZ = settings.get_profile("weldpath-fuzz")

_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**30), 10**30),
    st.sampled_from([0, -0.0, 1e-320, 1e308, 5, 2.5, -30]),
)
_scalars = st.one_of(_numbers, st.booleans(), st.none(), st.text(max_size=8))
_json = st.recursive(
    _scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)
_cell_text = st.one_of(
    st.text(string.printable, max_size=8),
    st.sampled_from(
        ["nan", "inf", "-inf", "1e309", "", " ", "1e300", "0", "-30", "30", "2", "#", '"', "1,2"]
    ),
)


def _run(*args: object) -> tuple[int, str]:
    r = run_cli(*map(str, args))
    code, out, err = r.returncode, r.stdout, r.stderr
    assert "Traceback" not in err and "Traceback" not in out
    assert code in (0, 1, 2, 3), (code, err)
    if code == 2:
        assert err.strip(), "exit 2 without a message"
    return code, err


def _no_half_written(folder: Path) -> None:
    for p in folder.rglob("*"):
        assert ".tmp-" not in p.name, f"left over: {p}"


@FUZZ
@given(
    rows=st.lists(st.lists(_cell_text, min_size=0, max_size=8), max_size=6),
    header=st.sampled_from(
        ["id,x,y,z", "id,x,y,z,nx,ny,nz", "id,x,x,y,z", "x,y,z", "", "id,x,y,z,ax,ay,az"]
    ),
)
def test_fuzz_csv_joints(scene_dir, tmp_path_factory, rows, header) -> None:
    tmp = tmp_path_factory.mktemp("csv")
    f = tmp / "j.csv"
    f.write_text(header + "\n" + "\n".join(",".join(r) for r in rows) + "\n")
    _run(
        "plan",
        "--mesh",
        scene_dir.meshes[0],
        "--joints",
        f,
        "--out",
        tmp / "o",
        "--no-figures",
        "--no-cache",
        "--no-progress",
        "--workers",
        "1",
    )
    _no_half_written(tmp)


@FUZZ
@given(
    data=st.one_of(
        _json,
        st.lists(
            st.fixed_dictionaries(
                {
                    "id": _scalars,
                    "position": st.one_of(st.lists(_numbers, min_size=3, max_size=3), _json),
                },
                optional={
                    "normal": st.one_of(st.lists(_numbers, min_size=3, max_size=3), _json),
                    "approach_x": _json,
                },
            ),
            max_size=4,
        ),
    )
)
def test_fuzz_json_joints(scene_dir, tmp_path_factory, data) -> None:
    tmp = tmp_path_factory.mktemp("json")
    f = tmp / "j.json"
    f.write_text(json.dumps(data))
    _run(
        "plan",
        "--mesh",
        scene_dir.meshes[0],
        "--joints",
        f,
        "--out",
        tmp / "o",
        "--no-figures",
        "--no-cache",
        "--no-progress",
        "--workers",
        "1",
    )
    _no_half_written(tmp)


_toml_values = st.one_of(
    st.sampled_from(
        [
            "nan",
            "inf",
            "-inf",
            "1e300",
            "-1",
            "0",
            "5",
            "true",
            '"x"',
            "[1, 2]",
            "{a = 1}",
            "1e-20",
            "3.5",
            '"astar26"',
            '"exact"',
            "100000",
        ]
    )
)
_toml_keys = st.sampled_from(
    [
        "cell",
        "clearance",
        "rule",
        "bounds",
        "max_snap",
        "max_memory_bytes",
        "margin_cells",
        "planner",
        "sequencer",
        "cache_dir",
        "workers",
        "mode",
        "seed",
        "home",
        "start",
        "closed",
        "alpha",
        "iterations",
        "far_warning_cells",
        "nope",
    ]
)


@FUZZ
@given(
    sections=st.dictionaries(
        st.sampled_from(["grid", "local", "sequence", "legs", "plan", "robot", "global", "other"]),
        st.dictionaries(_toml_keys, _toml_values, max_size=3),
        max_size=3,
    ),
    raw=st.one_of(st.none(), st.binary(max_size=40)),
)
def test_fuzz_config(scene_dir, tmp_path_factory, sections, raw) -> None:
    tmp = tmp_path_factory.mktemp("cfg")
    f = tmp / "c.toml"
    if raw is not None:
        f.write_bytes(raw)
    else:
        f.write_text(
            "".join(
                f"[{s}]\n" + "".join(f"{k} = {v}\n" for k, v in kv.items())
                for s, kv in sections.items()
            )
        )
    _run(
        "plan",
        "--mesh",
        scene_dir.meshes[0],
        "--joints",
        scene_dir.joints_file,
        "--out",
        tmp / "o",
        "--config",
        f,
        "--no-figures",
        "--no-cache",
        "--no-progress",
        "--workers",
        "1",
        "--bounds=-60,-60,-10,60,60,30",
    )
    _no_half_written(tmp)


_paths = st.sampled_from(
    [
        ("clearance",),
        ("cell",),
        ("lower_bound",),
        ("total_length",),
        ("gap",),
        ("optimal",),
        ("home",),
        ("closed",),
        ("sequence",),
        ("joints",),
        ("legs",),
        ("workpiece",),
        ("joints_sha256",),
        ("parameters",),
        ("schema",),
        ("units",),
        ("unreachable",),
        ("poses",),
        ("cycle_time",),
        ("times",),
        ("statistics",),
    ]
)


@FUZZ
@given(
    edits=st.lists(st.tuples(_paths, _json), max_size=3),
    leg_edit=st.one_of(st.none(), st.tuples(st.integers(0, 5), st.integers(0, 3), _json)),
    tokens=st.booleans(),
)
def test_fuzz_plan_files(plan_path, tmp_path_factory, edits, leg_edit, tokens) -> None:
    data = json.loads(plan_path.read_text())
    for (key,), value in edits:
        if key in ("clearance", "cell"):
            data["parameters"][key] = value
        else:
            data[key] = value
    if leg_edit is not None and isinstance(data.get("legs"), list) and data["legs"]:
        k, field, value = leg_edit
        leg = data["legs"][k % len(data["legs"])]
        if isinstance(leg, dict):
            name = ("waypoints", "length", "from", "min_clearance")[field]
            if name == "waypoints" and isinstance(leg.get("waypoints"), list) and leg["waypoints"]:
                leg["waypoints"][k % len(leg["waypoints"])] = value
            else:
                leg[name] = value
    text = json.dumps(data)
    if tokens:  # Python's NaN/Infinity tokens where a number was
        text = text.replace("5.0", "NaN", 1).replace("2.0", "Infinity", 1)
    f = plan_path.with_name(f"fuzz-{abs(hash(text)) % 10**12}.json")
    f.write_text(text)
    try:
        _run("check", f)
        _run("check", f, "--json")
    finally:
        f.unlink()


@FUZZ
@given(
    cut=st.integers(0, 2000),
    flips=st.lists(st.tuples(st.integers(0, 2000), st.integers(0, 255)), max_size=8),
    suffix=st.sampled_from([".stl", ".obj", ".ply"]),
)
def test_fuzz_meshes(scene_dir, tmp_path_factory, cut, flips, suffix) -> None:
    import trimesh

    tmp = tmp_path_factory.mktemp("mesh")
    src = tmp / f"part{suffix}"
    trimesh.creation.box(extents=(100, 100, 4)).export(src)
    raw = bytearray(src.read_bytes())
    for pos, byte in flips:
        if raw:
            raw[pos % len(raw)] = byte
    src.write_bytes(bytes(raw[: max(cut, 0) if cut < len(raw) else len(raw)]))
    _run(
        "plan",
        "--mesh",
        src,
        "--joints",
        scene_dir.joints_file,
        "--out",
        tmp / "o",
        "--no-figures",
        "--no-cache",
        "--no-progress",
        "--workers",
        "1",
    )
    _no_half_written(tmp)


# -- issue 19: ids, templates, frames, robot parameters, jobs files --------------------------

_hostile_ids = st.one_of(
    st.text(max_size=70),
    st.sampled_from(
        [
            "J1\nMoveL pEvil,v5000,fine,tool0;",
            "J1\r\nGLOBAL DEF evil( )",
            "J1\x1b[2J",
            "J1\u2028x",
            "J1\u202ex",
            "=cmd|' /C calc'!A0",
            "END",
            '";ENDMODULE',
        ]
    ),
)


def _moves(out: Path) -> tuple[list[object], ...]:
    """The moves (not the weld lines) the strict readers find in every program in ``out``."""
    from tests.outputs.readers import read_csv, read_krl, read_rapid, read_tp

    _, rapid, _ = read_rapid((out / "weldpath.mod").read_text())
    _, krl, _ = read_krl((out / "weldpath.src").read_text(), (out / "weldpath.dat").read_text())
    _, tp = read_tp((out / "WELDPATH.ls").read_text())
    rows = read_csv((out / "weldpath_poses.csv").read_text())
    moves: list[list[object]] = [[m for m in ms if m[0] != "weld"] for ms in (rapid, krl, tp)]
    return (*moves, [r["order"] for r in rows])


#: the moves of a plan's default export, by (plan file, sha256 of its bytes)
_DEFAULT_MOVES: dict[tuple[str, str], tuple[list[object], ...]] = {}


def _default_moves(plan: Path, out: Path) -> tuple[list[object], ...]:
    """The moves of ``plan``'s default export of every format (into ``out``), exported once
    per plan content: the examples vary the options, not the default they are compared with."""
    key = (str(plan), hashlib.sha256(plan.read_bytes()).hexdigest())
    if key not in _DEFAULT_MOVES:
        _run("export", plan, "--out", out, "--format", "rapid,krl,tp,csv")
        _DEFAULT_MOVES[key] = _moves(out)
    return _DEFAULT_MOVES[key]


def _exports_read_back(plan: Path, out: Path, *extra: object) -> int:
    """``export`` every format; on success the strict readers accept every file and find the
    same moves as in the default export (so no option added or removed a statement)."""
    code, err = _run("export", plan, "--out", out, "--format", "rapid,krl,tp,csv", *extra)
    if code == 0:
        if extra:
            assert _moves(out) == _default_moves(plan, out / "default")
        else:
            _moves(out)
        for p in out.iterdir():
            if p.is_dir():
                continue
            assert all(line.replace("\t", " ").isprintable() for line in p.read_text().split("\n"))
    else:
        assert err.isprintable() or all(line.isprintable() for line in err.splitlines())
    return code


@FUZZ
@given(ids=st.lists(_hostile_ids, min_size=2, max_size=4))
def test_fuzz_ids(scene_dir, tmp_path_factory, ids) -> None:
    """Any id: refused at the door (exit 2, a printable message) or planned, and then every
    exporter's output reads back with one weld line per joint."""
    tmp = tmp_path_factory.mktemp("ids")
    f = tmp / "j.json"
    rows = [
        {"id": i, "position": [-30.0 + 20 * k, 10.0, 2.0], "normal": [0, 0, 1]}
        for k, i in enumerate(ids)
    ]
    f.write_text(json.dumps(rows))
    code, err = _run(
        "plan",
        "--mesh",
        scene_dir.meshes[0],
        "--joints",
        f,
        "--out",
        tmp / "o",
        "--no-figures",
        "--no-cache",
        "--no-progress",
        "--workers",
        "1",
    )
    assert all(line.isprintable() for line in err.splitlines())
    if code == 0:
        assert _exports_read_back(tmp / "o" / "plan.json", tmp / "e") == 0
    _no_half_written(tmp)


_templates = st.one_of(
    st.text(max_size=40),
    st.builds(
        lambda a, f, s, b: f"{a}{{{f}{s}}}{b}",
        st.text(string.printable, max_size=6),
        st.sampled_from(["target", "id", "n", "0", "", "id[0]", "n.real", "target.__class__"]),
        st.sampled_from(["", ":03d", ":>9", ":s", ":d", "!r", ":>1000000000", ":.2f", ":{n}"]),
        st.text(string.printable, max_size=6),
    ),
)


@FUZZ
@given(template=_templates)
def test_fuzz_weld_templates(plan_path, tmp_path_factory, template) -> None:
    tmp = tmp_path_factory.mktemp("tpl")
    _exports_read_back(plan_path, tmp / "e", "--weld-template", template)
    _no_half_written(tmp)


@FUZZ
@given(frame=st.lists(_numbers, min_size=6, max_size=6), extra=st.booleans())
def test_fuzz_frames(plan_path, tmp_path_factory, frame, extra) -> None:
    tmp = tmp_path_factory.mktemp("frame")
    text = ",".join(str(v) for v in frame) + (",1" if extra else "")
    if _exports_read_back(plan_path, tmp / "e", f"--frame={text}") == 0:
        mod = (tmp / "e" / "weldpath.mod").read_text()
        assert max(len(n) for n in re.findall(r"[-\d.eE+]+", mod)) < 30  # no 300-digit number
    _no_half_written(tmp)


_robot_keys = st.sampled_from(
    ["speed", "accel", "jerk", "blend", "weld", "gun_close", "gun_open", "engine", "reference"]
)


@FUZZ
@given(settings_=st.dictionaries(_robot_keys, _toml_values, max_size=3))
def test_fuzz_robot_parameters(scene_dir, tmp_path_factory, settings_) -> None:
    """Robot numbers anywhere up to the float limits: exit 2, or a plan whose cycle time is
    finite and whose programs read back."""
    tmp = tmp_path_factory.mktemp("robot")
    sets = [a for k, v in settings_.items() for a in ("--set", f"robot.{k}={v}")]
    code, _ = _run(
        "plan",
        "--mesh",
        scene_dir.meshes[0],
        "--joints",
        scene_dir.joints_file,
        "--out",
        tmp / "o",
        "--no-figures",
        "--no-cache",
        "--no-progress",
        "--workers",
        "1",
        *sets,
    )
    if code == 0:
        data = json.loads((tmp / "o" / "plan.json").read_text())
        assert data["cycle_time"] is None or 0 <= data["cycle_time"]["total"] < 1e9
        assert _exports_read_back(tmp / "o" / "plan.json", tmp / "e") == 0
    _no_half_written(tmp)


@FUZZ
@given(
    jobs=st.lists(
        st.fixed_dictionaries(
            {
                "name": st.one_of(
                    st.text(max_size=12),
                    st.sampled_from(["a", "b", "summary.csv", "summary.html", "..", "a/b", ".x"]),
                ),
                "joints": st.sampled_from(["JOINTS", "/dev/zero", "FIFO", "missing.csv", "."]),
            },
            optional={
                "meshes": st.lists(
                    st.sampled_from(["MESH", "/dev/zero", "FIFO", "missing.stl", "."]), max_size=2
                ),
                "units": st.sampled_from(["mm", "m", "in", "km", "5"]),
                "params": st.sampled_from(
                    ["{}", "{grid = {cell = 1e300}}", "{robot = {weld = 1e308}}", "5", '"x"']
                ),
            },
        ),
        max_size=3,
    ),
    raw=st.one_of(st.none(), st.binary(max_size=40)),
)
def test_fuzz_jobs_files(scene_dir, tmp_path_factory, jobs, raw) -> None:
    """Generated jobs files (names, devices, FIFOs, folders, bad units and parameters): exit 0,
    1 (a job failed) or 2, never a hang or a traceback."""
    tmp = tmp_path_factory.mktemp("jobs")
    fifo = tmp / "fifo"
    if hasattr(os, "mkfifo"):
        os.mkfifo(fifo)
    f = tmp / "jobs.toml"
    if raw is not None:
        f.write_bytes(raw)
    else:
        names = {
            "JOINTS": str(scene_dir.joints_file),
            "MESH": str(scene_dir.meshes[0]),
            "FIFO": str(fifo),
        }

        def value(v: object) -> str:
            if isinstance(v, list):
                return "[" + ", ".join(value(x) for x in v) + "]"
            return json.dumps(names.get(str(v), str(v)))

        text = ""
        for job in jobs:
            text += "[[job]]\n"
            for k, v in job.items():
                text += f"{k} = {v}\n" if k == "params" else f"{k} = {value(v)}\n"
        f.write_text(text)
    _run("batch", f, "--out", tmp / "o", "--no-cache", "--no-progress", "--workers", "1")
    _no_half_written(tmp)
