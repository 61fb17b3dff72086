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
    return bool(names & {"jit", "jit_nogil", "njit", "inline"})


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


PACKAGE = CORE.parent


def _parameters(node: ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda, method: bool) -> int:
    """Parameters of a function: positional, keyword-only, ``*args``, ``**kwargs``; the first of
    a method (self / cls) not counted."""
    a = node.args
    n = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)
    return n - 1 if method and (a.posonlyargs or a.args) else n


def _every_function(source: str) -> dict[str, int]:
    """Qualified name -> parameter count of every function, method and lambda of ``source``."""
    out: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str, in_class: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.", True)
            elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                static = any(isinstance(d, ast.Name) and d.id == "staticmethod" for d in child.decorator_list)
                out[f"{prefix}{child.name}"] = _parameters(child, in_class and not static)
                visit(child, f"{prefix}{child.name}.", False)
            elif isinstance(child, ast.Lambda):
                out[f"{prefix}<lambda@{child.lineno}>"] = _parameters(child, False)
                visit(child, prefix, False)
            else:
                visit(child, prefix, in_class and not isinstance(child, ast.stmt))

    visit(ast.parse(source), "", False)
    return out


def test_the_scan_counts_parameters_as_a_caller_passes_them() -> None:
    source = ("def f(a, b, /, c, *args, d, e=1, **kw): pass\n"
              "class C:\n"
              "    def m(self, a, *, b): pass\n"
              "    @classmethod\n"
              "    def k(cls, a): pass\n"
              "    @staticmethod\n"
              "    def s(a, b): g = lambda x, y: x\n")
    assert _every_function(source) == {"f": 7, "C.m": 2, "C.k": 1, "C.s": 2, "C.s.<lambda@7>": 2}


def test_no_function_of_the_package_takes_more_than_ten_parameters() -> None:
    counts = {f"{path.relative_to(PACKAGE).as_posix()}::{name}": n
              for path in sorted(PACKAGE.rglob("*.py")) for name, n in _every_function(path.read_text()).items()}
    # the scan sees the whole package: the kernels above, ROS nodes, the campaign
    assert counts["core/model/fastpath.py::accel"] <= 5
    assert "ros/estimate_message.py::descent_estimate" in counts
    assert "campaign/bag_estimate.py::estimate_bag" in counts
    assert len(counts) > 1000
    over = {name: n for name, n in counts.items() if n > LIMIT}
    assert over == {}, f"functions with more than {LIMIT} parameters: {over}"
