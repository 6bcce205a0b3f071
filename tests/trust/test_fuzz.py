"""Fuzzing: generated joint files (CSV, JSON), configuration files, plan files for ``check``
and mutated meshes. The property: exit 0, or exit 2 (1 for a plan that fails its check) with
a message, never a traceback, and nothing half-written.

In process (``weldpath.cli.main.main``) for speed. The ``ci`` profile runs a few hundred
cases in all; ``WELDPATH_FUZZ_EXAMPLES=N`` runs N per test."""

from __future__ import annotations

import json
import os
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
