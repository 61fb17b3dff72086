"""msg_docs/ documents every topic, service and parameter of the nodes, and the shipped layouts
and parameter files reference only documented topics and declared parameters."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
import yaml
from nodes_harness import Listener, estimator, stability
from ros_helpers import REPO

from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.core.model.system import load_system
from parachute_ros.ros.estimator_params import ALL_SPECS, CORE_SPECS, NODE_SPECS
from parachute_ros.ros.params import check_value
from parachute_ros.ros.stability_params import BASE_SPECS, set_specs
from parachute_ros.ros.stability_params import NODE_SPECS as STABILITY_NODE_SPECS

DOCS = REPO / "msg_docs"
TOPICS_MD = DOCS / "topics.md"


def _documented_topics() -> set[str]:
    """Every `name` in backticks in msg_docs that looks like a topic, without the leading slash."""
    text = "\n".join(p.read_text() for p in DOCS.glob("*.md"))
    names = set()
    for m in re.finditer(r"`(/?[a-z_~][a-z0-9_/~]*)`", text):
        name = m.group(1).lstrip("/")
        if "/" in name or name in ("diagnostics", "clock", "baro", "estimate", "tf"):
            names.add(name)
    names |= {f"stability/ground/{n.split('/', 1)[1]}" for n in names if n.startswith("stability/")}
    return names


def _topic_of(path: str, documented: set[str], sep: str) -> str:
    """The documented topic a Foxglove (``/t.f.g``) or PlotJuggler (``/t/f/g``) path starts with."""
    if sep == ".":
        return path.split(".", 1)[0].lstrip("/")
    parts = path.lstrip("/").split("/")
    for n in range(len(parts), 0, -1):
        if "/".join(parts[:n]) in documented:
            return "/".join(parts[:n])
    return path


def test_every_topic_of_the_layouts_is_documented() -> None:
    documented = _documented_topics()
    fox = json.loads((REPO / "config/foxglove_layout.json").read_text())
    named: set[str] = set()
    for panel in fox["configById"].values():
        for p in panel.get("paths", []):
            named.add(_topic_of(p["value"], documented, "."))
        for key in ("topicToRender", "topicPath"):
            if key in panel:
                named.add(panel[key].lstrip("/"))
    root = ET.parse(REPO / "config/plotjuggler_layout.xml").getroot()
    pj = {_topic_of(c.get("name", ""), documented, "/") for c in root.iter("curve")}
    selected = root.find(".//selected_topics")
    assert selected is not None
    pj |= {t.lstrip("/") for t in selected.get("value", "").split(";")}
    assert len(named) >= 7 and len(pj) >= 7
    assert sorted((named | pj) - documented) == []


def test_every_parameter_is_documented_with_its_default() -> None:
    text = TOPICS_MD.read_text()
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `([a-z_.0-9]+)` \| [a-z ]+ \| ([^|]+) \|", text, re.M)}
    for spec in (*NODE_SPECS, *BASE_SPECS, *STABILITY_NODE_SPECS):
        assert spec.name in rows, spec.name
        d = spec.default
        shown = repr(d) if isinstance(d, str | list) else str(d).lower() if isinstance(d, bool) else f"{d:g}"
        assert rows[spec.name].strip() == f"`{shown}`", spec.name
    for spec in set_specs(load_system("default")):
        assert rows.get(spec.name, "").strip() == "file", spec.name
    estimator_md = "".join((DOCS / f).read_text() for f in ("estimator.md", "estimator_parameters.md"))
    missing = [s.name for s in CORE_SPECS if f"`{s.name}`" not in estimator_md + text]
    assert missing == [], f"filter parameters not documented in msg_docs/estimator.md: {missing}"


def _params_of(path: Path, node: str) -> dict[str, Any]:
    doc = yaml.safe_load(path.read_text())

    def flat(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in tree.items():
            if isinstance(v, dict):
                out.update(flat(v, f"{prefix}{k}."))
            else:
                out[f"{prefix}{k}"] = v
        return out

    return flat(doc[node]["ros__parameters"])


def test_shipped_parameter_files_hold_declared_valid_values() -> None:
    specs = {s.name: s for s in ALL_SPECS}
    for name, value in _params_of(REPO / "config/estimator_node.yaml", "/**/descent_estimator").items():
        assert check_value(specs[name], float(value) if isinstance(value, int) and specs[name].kind == "float"
                           else value) is not None
    stab = {s.name: s for s in (*BASE_SPECS, *STABILITY_NODE_SPECS, *set_specs(load_system("default")))}
    for name, value in _params_of(REPO / "config/stability.yaml", "/**/stability_margins").items():
        check_value(stab[name], value)


@pytest.mark.ros
@pytest.mark.slow
def test_every_topic_and_service_the_running_nodes_offer_is_documented(tmp_path: Path) -> None:
    documented = _documented_topics()
    text = TOPICS_MD.read_text()
    lis = Listener("docs_probe")
    nodes = []
    try:
        cfg = tmp_path / "estimator.yaml"
        cfg.write_text(yaml.safe_dump(EstimatorConfig.defaults().as_ros_parameters()))
        nodes = [estimator(tmp_path / "e.log", sim_time=False, estimator_yaml=cfg), stability(tmp_path / "s.log")]
        graph = lis.node
        lis.wait_for(lambda: {"descent_estimator", "stability_margins"} <= set(graph.get_node_names()), 10.0,
                     "the nodes in the graph")
        lis.wait_for(lambda: len(graph.get_publisher_names_and_types_by_node("stability_margins", "/")) >= 5, 10.0,
                     "the publishers of stability_margins")
        seen = {}
        for node in ("descent_estimator", "stability_margins"):
            for getter in (graph.get_publisher_names_and_types_by_node,
                           graph.get_subscriber_names_and_types_by_node):
                for name, types in getter(node, "/"):
                    seen[name.lstrip("/")] = types[0]
            for name, types in graph.get_service_names_and_types_by_node(node, "/"):
                if types[0].startswith(("std_srvs/", "parachute_ros_interfaces/")):
                    seen[name.lstrip("/")] = types[0]
        ours = {n: t for n, t in seen.items() if n not in ("rosout", "parameter_events")}
        # estimate, estimate/odometry, estimate/markers, tf, imu/data, baro, diagnostics, stability/margins,
        # stability/report, stability/ground/margins, stability/ground/report, ~/reset, ~/enable
        assert len(ours) >= 13, sorted(ours)
        for name, msg_type in ours.items():
            short = name.replace("descent_estimator/", "~/")
            assert short in documented or short in text, name
            assert f"`{msg_type}`" in text, msg_type
    finally:
        for n in nodes:
            assert n.stop() == 0
        lis.close()
