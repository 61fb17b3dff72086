"""Package structure: the physics core never imports ROS; no module imports itself through a circle;
each domain imports only the layers below it (the bag reader nothing of the estimator)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "parachute_ros"
CORE = PACKAGE / "core"
FORBIDDEN = ("rclpy", "sensor_msgs", "nav_msgs", "std_msgs", "geometry_msgs", "diagnostic_msgs",
             "rosgraph_msgs", "std_srvs", "builtin_interfaces", "rosbags", "ament_index_python",
             "parachute_ros_interfaces", "tf2_msgs", "visualization_msgs", "launch", "launch_ros")


def test_core_sources_import_no_ros() -> None:
    offenders = []
    for path in CORE.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            offenders += [f"{path.name}: {n}" for n in names if n.split(".")[0] in FORBIDDEN]
    assert offenders == []


def test_importing_every_core_module_loads_no_ros_package() -> None:
    modules = sorted(
        "parachute_ros.core." + ".".join(p.relative_to(CORE).with_suffix("").parts)
        for p in CORE.rglob("*.py") if p.name != "__init__.py"
    )
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r})\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
    assert len(modules) >= 10


def _imports(path: Path, name: str, is_package: bool, known: set[str]) -> set[str]:
    """Modules of this package that ``path`` imports anywhere (also inside functions), except
    under ``if TYPE_CHECKING:`` (annotations only, never executed)."""
    deps: set[str] = set()

    def visit(nodes: list[ast.stmt] | list[ast.AST]) -> None:
        for node in nodes:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                continue
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split(".") if is_package else name.split(".")[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    target = ".".join([*base, *([node.module] if node.module else [])])
                else:
                    target = node.module or ""
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    deps.update({sub} if sub in known else {target} if target in known else set())
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name in known)
            visit(list(ast.iter_child_nodes(node)))

    visit(ast.parse(path.read_text()).body)
    return deps - {name}


def _package_files() -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (its file, it is a package's __init__)."""
    files = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        files[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    return files


def test_no_import_circle() -> None:
    """Strongly connected components of the import graph (function-local imports included)."""
    files = _package_files()
    graph = {m: _imports(p, m, pkg, set(files)) for m, (p, pkg) in files.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in graph:
        if v not in index:
            connect(v)
    assert circles == []
    assert len(graph) >= 50


def _domain(module: str) -> str:
    """``parachute_ros.core.model.kernel`` -> ``core.model``; ``parachute_ros.bag.reader`` ->
    ``bag``; the core's shared modules (errors, jit, paths, validate) -> ``core``."""
    parts = [*module.split("."), "", ""]
    if parts[1] == "core":
        sub = PACKAGE / "core" / parts[2]
        return f"core.{parts[2]}" if sub.is_dir() else "core"
    return parts[1] or parts[0]


# what each domain may import besides itself: the layering of the package (model at the bottom;
# the bag reader knows the core's sample types and nothing of the estimator)
LAYERS = {
    "core": set(),
    "core.model": {"core"},
    "core.sensors": {"core", "core.model"},
    "core.intake": {"core"},
    "core.simulation": {"core", "core.model"},
    "core.stability": {"core", "core.model", "core.simulation"},
    "core.estimation": {"core", "core.model", "core.sensors", "core.intake"},
    "core.evaluation": {"core", "core.model", "core.sensors", "core.estimation"},
    "bag": {"core", "core.model", "core.sensors", "core.simulation"},
}


def test_each_domain_imports_only_the_layers_below_it() -> None:
    files = _package_files()
    crossings = {(_domain(m), _domain(d), m, d) for m, (p, pkg) in files.items()
                 for d in _imports(p, m, pkg, set(files))}
    bad = sorted(f"{m} -> {d}" for a, b, m, d in crossings
                 if a != b and a in LAYERS and b not in LAYERS[a])
    assert bad == []
    assert {_domain(m) for m in files} >= set(LAYERS)  # every domain exists
