"""The compiled kernels take typed bundles, not long argument lists (issue 15: no function with
more than ~10 parameters). Read from the source, so it also holds where numba is missing."""

from __future__ import annotations

import ast
from pathlib import Path

CORE = Path(__file__).resolve().parents[1] / "parachute_ros" / "core"
LIMIT = 10


def _compiled(node: ast.FunctionDef) -> bool:
    names = {d.id if isinstance(d, ast.Name) else getattr(d, "attr", "") for d in
             (dec.func if isinstance(dec, ast.Call) else dec for dec in node.decorator_list)}
    return bool(names & {"jit", "njit", "inline"})


def _counts() -> dict[str, dict[str, int]]:
    out: dict[str, dict[str, int]] = {}
    for path in sorted(CORE.rglob("*.py")):
        rel = path.relative_to(CORE).as_posix()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef) and _compiled(node):
                a = node.args
                out.setdefault(rel, {})[node.name] = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
    return out


def test_compiled_kernels_take_at_most_ten_parameters() -> None:
    counts = _counts()
    # the scan sees the kernels this test is about
    assert counts["estimation3d/run.py"]["_loop"] == 7
    assert counts["simulation/dop853_3d.py"]["_rhs3"] == 7
    assert counts["model/kernel.py"]["forces_of"] <= 7 and counts["model/fastpath.py"]["accel"] <= 5
    assert sum(len(v) for v in counts.values()) > 60
    over = {f"{rel}::{name}": n for rel, funcs in counts.items() for name, n in funcs.items()
            if n > LIMIT}
    assert over == {}
