"""Checks of the launch files without ``launch`` (not a wheel): what they name must exist.

:func:`check_python_launch` runs ``generate_launch_description()`` against stand-ins of the five
classes the file uses (``LaunchDescription``, ``DeclareLaunchArgument``, ``LaunchConfiguration``,
``PathJoinSubstitution``, ``launch_ros``'s ``Node`` and ``FindPackageShare``), resolves every
substitution with the arguments' defaults (``FindPackageShare`` through ``ament_index_python``
on the given prefix, as launch_ros does) and checks each node; :func:`check_xml_launch` does the
same for the XML twin (``$(var ...)``, ``$(find-pkg-share ...)``). Each node must name an
executable in ``<prefix>/lib/<package>`` (where ``ros2 run`` looks), parameter files that exist
in the installed share, parameters the node declares (in the files' sections for the node too)
and remappings of topics the node uses. Both return the nodes as comparable dicts.
"""

from __future__ import annotations

import contextlib
import os
import re
import runpy
import sys
import types
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

PACKAGE = "parachute_ros"


def declared(executable: str) -> set[str]:
    """Every parameter name the node of ``executable`` declares (built-ins included)."""
    from parachute_ros.core.model.system import load_system
    from parachute_ros.ros.estimator_params import ALL_SPECS
    from parachute_ros.ros.params import BUILTIN
    from parachute_ros.ros.stability_params import BASE_SPECS, NODE_SPECS, set_specs

    specs = ALL_SPECS if executable == "descent_estimator" else (*BASE_SPECS, *NODE_SPECS,
                                                                 *set_specs(load_system("default")))
    return {s.name for s in specs} | set(BUILTIN)


def topics(executable: str) -> set[str]:
    """Relative topic names the node subscribes or publishes (the remappable ones)."""
    from parachute_ros.ros import conversions, estimator_outputs, stability_margins

    if executable == "descent_estimator":
        return {"imu/data", "baro", estimator_outputs.ESTIMATE_TOPIC, estimator_outputs.MARKERS_TOPIC,
                conversions.ODOMETRY_TOPIC}
    return {stability_margins.ESTIMATE_TOPIC, *(f"{p}{s}" for p in stability_margins.PREFIXES
                                                for s in ("margins", "report"))}


@contextlib.contextmanager
def _ament(prefix: Path) -> Iterator[None]:
    old = os.environ.get("AMENT_PREFIX_PATH")
    os.environ["AMENT_PREFIX_PATH"] = str(prefix)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("AMENT_PREFIX_PATH", None)
        else:
            os.environ["AMENT_PREFIX_PATH"] = old


def _share(package: str) -> str:
    from ament_index_python.packages import get_package_share_directory

    return get_package_share_directory(package)


def _flat(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _check_node(node: dict[str, Any], prefix: Path) -> None:
    exe = node["executable"]
    assert node["package"] == PACKAGE
    path = prefix / "lib" / PACKAGE / exe
    assert path.is_file() and os.access(path, os.X_OK), f"{exe}: not an installed executable ({path})"
    names = declared(exe)
    for f in node["files"]:
        file = Path(f)
        assert file.is_file() and file.is_relative_to(prefix / "share" / PACKAGE), f"{exe}: parameter file {file}"
        doc = yaml.safe_load(file.read_text())
        sections = [k for k in doc if k in (exe, f"/{exe}", f"/**/{exe}", "/**")]
        assert sections, f"{file}: no section for node {exe!r} in any namespace"
        for key in sections:
            unknown = set(_flat(doc[key]["ros__parameters"])) - names
            assert not unknown, f"{file}: parameters {exe} does not declare: {sorted(unknown)}"
    unknown = set(node["overrides"]) - names
    assert not unknown, f"{exe}: launch parameters it does not declare: {sorted(unknown)}"
    used = topics(exe)
    for src, _ in node["remappings"]:
        assert src in used, f"{exe}: remapping of {src!r}, a topic it does not use ({sorted(used)})"


class _Sub:
    """A stand-in substitution: ('arg', name), ('share', package) or ('join', parts)."""

    def __init__(self, kind: str, value: Any) -> None:
        self.kind, self.value = kind, value


def _stand_ins(record: dict[str, list[Any]]) -> dict[str, types.ModuleType]:
    def module(name: str, **attrs: Any) -> types.ModuleType:
        m = types.ModuleType(name)
        m.__dict__.update(attrs)
        return m

    def declare(name: str, default_value: Any = "", description: str = "") -> tuple[str, str, Any]:
        record["args"].append((name, default_value, description))
        return ("arg", name, default_value)

    def node(**kwargs: Any) -> dict[str, Any]:
        record["nodes"].append(kwargs)
        return kwargs

    return {
        "launch": module("launch", LaunchDescription=lambda entities: list(entities)),
        "launch.actions": module("launch.actions", DeclareLaunchArgument=declare),
        "launch.substitutions": module("launch.substitutions",
                                       LaunchConfiguration=lambda name: _Sub("arg", name),
                                       PathJoinSubstitution=lambda parts: _Sub("join", list(parts))),
        "launch_ros": module("launch_ros"),
        "launch_ros.actions": module("launch_ros.actions", Node=node),
        "launch_ros.substitutions": module("launch_ros.substitutions",
                                           FindPackageShare=lambda package: _Sub("share", package)),
    }


def check_python_launch(path: Path, prefix: Path) -> list[dict[str, Any]]:
    compile(path.read_text(), str(path), "exec")  # it parses
    record: dict[str, list[Any]] = {"args": [], "nodes": []}
    saved = {k: sys.modules.get(k) for k in _stand_ins(record)}
    sys.modules.update(_stand_ins(record))
    try:
        runpy.run_path(str(path))["generate_launch_description"]()
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v
    defaults = {name: default for name, default, _ in record["args"]}
    with _ament(prefix):
        def value(x: Any) -> str:
            if isinstance(x, _Sub):
                if x.kind == "arg":
                    assert x.value in defaults, f"LaunchConfiguration {x.value!r} of no declared argument"
                    return value(defaults[x.value])
                if x.kind == "share":
                    return _share(x.value)
                return os.path.join(*(value(p) for p in x.value))
            if isinstance(x, list):
                return "".join(value(p) for p in x)
            return str(x)

        nodes = []
        for n in record["nodes"]:
            files = [value(p) for p in n["parameters"] if not isinstance(p, dict)]
            overrides = {k: value(v) for p in n["parameters"] if isinstance(p, dict) for k, v in p.items()}
            nodes.append({"package": n["package"], "executable": n["executable"], "name": n["name"],
                          "namespace": value(n.get("namespace", "")), "files": files, "overrides": overrides,
                          "remappings": [(value(a), value(b)) for a, b in n.get("remappings", [])]})
    for n in nodes:
        _check_node(n, prefix)
    return nodes


def check_xml_launch(path: Path, prefix: Path) -> list[dict[str, Any]]:
    root = ET.parse(path).getroot()
    assert root.tag == "launch"
    defaults: dict[str, str] = {}
    with _ament(prefix):
        def value(text: str) -> str:
            def one(m: re.Match[str]) -> str:
                kind, arg = m.group(1), m.group(2)
                if kind == "var":
                    assert arg in defaults, f"$(var {arg}) of no declared argument"
                    return defaults[arg]
                assert kind == "find-pkg-share", m.group(0)
                return _share(arg)
            return re.sub(r"\$\(([a-z-]+) ([^)]+)\)", one, text)

        for arg in root.findall("arg"):
            defaults[arg.get("name", "")] = value(arg.get("default", ""))
        nodes = []
        for n in root.findall("node"):
            params = n.findall("param")
            nodes.append({"package": n.get("pkg"), "executable": n.get("exec"), "name": n.get("name"),
                          "namespace": value(n.get("namespace", "")),
                          "files": [os.path.normpath(value(p.get("from", ""))) for p in params if p.get("from")],
                          "overrides": {p.get("name"): value(p.get("value", "")) for p in params if p.get("name")},
                          "remappings": [(value(r.get("from", "")), value(r.get("to", "")))
                                         for r in n.findall("remap")]})
    for n in nodes:
        _check_node(n, prefix)
    return nodes
