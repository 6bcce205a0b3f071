"""No compiled kernel that Python calls returns a named tuple.

Numba boxes a named tuple result by calling its Python class. A Ctrl-C whose handler runs
inside that call (the CLI's handler raises KeyboardInterrupt) leaves the boxing half done, and
the process then crashes: before the grid search returned a plain tuple, about 3 % of the
Ctrl-Cs during the legs stage ended the run with a segmentation fault instead of exit 130
(tests/trust/test_sigint.py). A small script that calls such a kernel in a loop under a
stream of SIGINTs crashed in 3 of 6 runs, and 0 of 6 with a plain tuple. Kernels called from
Python (public names) therefore return plain tuples; private helpers called only from
compiled code may return named tuples (nothing is boxed there).
"""

from __future__ import annotations

import ast
from pathlib import Path

import weldpath

SRC = Path(weldpath.__file__).parent


def _compiled(fn: ast.FunctionDef) -> bool:
    return any(
        "njit" in ast.unparse(d) or ast.unparse(d) in ("_hot", "hot") for d in fn.decorator_list
    )


def _named_tuples(tree: ast.Module) -> set[str]:
    return {
        n.name
        for n in ast.walk(tree)
        if isinstance(n, ast.ClassDef)
        and any(ast.unparse(b).split(".")[-1] == "NamedTuple" for b in n.bases)
    }


def named_tuple_returns(root: Path = SRC) -> list[str]:
    """``module:function -> Class`` for every public compiled function under ``root``
    returning a named tuple defined there."""
    # only the files that can hold either (a decorator _compiled counts has "njit" or "hot"
    # in its text): parsing and walking all of them took 1.5-2.7 s
    texts = {p: p.read_text() for p in root.rglob("*.py")}
    kernels = {p for p, t in texts.items() if "njit" in t or "hot" in t}
    trees = {p: ast.parse(t) for p, t in texts.items() if p in kernels or "NamedTuple" in t}
    nts = set().union(*(_named_tuples(t) for p, t in trees.items() if "NamedTuple" in texts[p]))
    found = []
    for path, tree in trees.items():
        if path not in kernels:
            continue
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef) or fn.name.startswith("_"):
                continue
            if not _compiled(fn):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.Return) and isinstance(node.value, ast.Call):
                    name = ast.unparse(node.value.func).split(".")[-1]
                    if name in nts:
                        found.append(f"{path.relative_to(root)}:{fn.name} -> {name}")
    return found


def test_no_public_kernel_returns_a_named_tuple() -> None:
    assert named_tuple_returns() == []


def test_the_scan_sees_a_named_tuple_return(tmp_path: Path) -> None:
    """The scan finds the pattern it forbids (so the test above can fail), and lets a private
    helper and a plain tuple pass."""
    (tmp_path / "types.py").write_text(
        "from typing import NamedTuple\nclass R(NamedTuple):\n    a: int\n"
    )
    (tmp_path / "k.py").write_text(
        "from numba import njit\nfrom types import R\n"
        "@njit(cache=True)\ndef k(x):\n    return R(x)\n"
        "@njit(cache=True)\ndef _inner(x):\n    return R(x)\n"
        "@njit(cache=True)\ndef plain(x):\n    return (x, x)\n"
    )
    assert named_tuple_returns(tmp_path) == ["k.py:k -> R"]
