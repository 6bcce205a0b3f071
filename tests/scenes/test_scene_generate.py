"""The generator is deterministic and the shipped package data is exactly its output."""

from __future__ import annotations

from weldpath.scenes import DATA_SCENES, get_scene
from weldpath.scenes.generate import build_files, main


def test_shipped_data_equals_generator_output() -> None:
    built = build_files()
    assert set(built) == set(DATA_SCENES)  # biw is generated at run time, not shipped
    for name in DATA_SCENES:
        scene = get_scene(name)
        shipped = {p.name: p.read_bytes() for p in (*scene.meshes, scene.joints)}
        assert shipped == built[name], (
            f"regenerate with python -m weldpath.scenes.generate ({name})"
        )


def test_generator_cli_is_byte_identical_on_rerun(tmp_path) -> None:
    first, second = tmp_path / "a", tmp_path / "b"
    assert main(["--out", str(first)]) == 0
    assert main(["--out", str(second)]) == 0
    files_a = sorted(p.relative_to(first) for p in first.rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(second) for p in second.rglob("*") if p.is_file())
    assert files_a == files_b and len(files_a) == 5
    for rel in files_a:
        assert (first / rel).read_bytes() == (second / rel).read_bytes()
