"""The stability node with the estimator's learned constants (``learned_constants: true``): the
margins of the system as identified so far with their sigma on ``stability/margins``, the file's
on ``stability/ground/margins``, the estimate's spin rate, and a malformed estimate refused with a
counted reason while the last result stands. The node runs in this process (test domain); its
outputs are taken from DDS by a second node of the same context."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from nodes_harness import use_test_domain

from parachute_ros.core.identification.learned import learned_margins
from parachute_ros.core.model.system import load_system
from parachute_ros.core.stability.margins import analyze

SYSTEM = "cruciform_4to1"
NAMES = ["altitude", "theta", "u", "w", "q", "log_k11", "log_k33", "log_drag_scale"]
LOG_K33, SD_K33 = 0.25, 0.1


@pytest.fixture(scope="module")
def ctx() -> Iterator[Any]:
    import rclpy

    use_test_domain()
    context = rclpy.Context()
    rclpy.init(context=context, args=[])
    yield context
    rclpy.shutdown(context=context)


class Harness:
    def __init__(self, ctx: Any, **params: Any) -> None:
        from parachute_ros_interfaces.msg import DescentEstimate, StabilityMargins
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from std_msgs.msg import String

        from parachute_ros.ros.stability_margins import StabilityMarginsNode

        self.node = StabilityMarginsNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in {"system": SYSTEM, "rate_hz": 50.0, **params}.items()])
        self.probe = __import__("rclpy").create_node("learned_probe", context=ctx)
        self.got: dict[str, list[Any]] = {"stability/margins": [], "stability/ground/margins": [],
                                          "stability/report": []}
        for topic, kind in (("stability/margins", StabilityMargins), ("stability/ground/margins", StabilityMargins),
                            ("stability/report", String)):
            self.probe.create_subscription(kind, topic, lambda m, t=topic: self.got[t].append(m), 10)
        self.pub = self.probe.create_publisher(DescentEstimate, "estimate", 10)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.probe)
        outs = (*self.node.pub_margins.values(), self.node.pub_report["stability/"])
        self.spin_until(lambda: self.pub.get_subscription_count() > 0
                        and all(p.get_subscription_count() > 0 for p in outs), "the node and the probe matched")

    def spin_until(self, cond: Callable[[], bool], what: str, timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                raise TimeoutError(what)
            self.ex.spin_once(timeout_sec=0.05)

    def send(self, sec: int, *, state: list[float] | None = None, cov: list[float] | None = None,
             names: list[str] = NAMES, spin: float = 0.0) -> None:
        from parachute_ros_interfaces.msg import DescentEstimate

        m = DescentEstimate()
        m.header.stamp.sec, m.header.frame_id = sec, "odom"
        m.altitude, m.speed, m.spin_rate = 1000.0, 7.0, spin
        m.state_names = names
        m.state = state if state is not None else [1000.0, 0.0, 0.0, 7.0, 0.0, 0.0, LOG_K33, 0.0]
        if cov is None:
            p = np.diag([4.0, 0.01, 0.01, 0.01, 0.01, 0.0, SD_K33**2, 0.0])
            cov = p.ravel().tolist()
        m.covariance = cov
        self.pub.publish(m)

    def close(self) -> None:
        self.ex.shutdown()
        self.probe.destroy_node()
        self.node.destroy_node()


def test_margins_of_the_learned_k33_carry_sigma_and_the_ground_stays_the_files(ctx: Any) -> None:
    h = Harness(ctx, **{"learned_constants": True, "learned.apparent_mass": "system"})
    try:
        h.send(100, spin=0.8)
        h.spin_until(lambda: len(h.got["stability/margins"]) >= 1 and len(h.got["stability/ground/margins"]) >= 1
                     and len(h.got["stability/report"]) >= 1, "margins")
        m, g = h.got["stability/margins"][-1], h.got["stability/ground/margins"][-1]
        s = load_system(SYSTEM)
        file_at_h = analyze(s, altitude_m=1000.0).to_json_dict()
        cov = np.diag([0.0, SD_K33**2, 0.0])  # log_k11, log_k33, log_drag_scale in the state's order
        want = learned_margins(s, {"log_k11": 0.0, "log_k33": LOG_K33, "log_drag_scale": 0.0}, cov,
                               altitude_m=1000.0)
        k33 = s.apparent_mass.reference_coefficients()[1]
        assert list(m.identified_parameters) == ["drag_scale", "k11", "k33"]
        assert m.identified_values[2] == pytest.approx(k33 * math.exp(LOG_K33), rel=1e-12)
        assert m.identified_sigmas[2] == pytest.approx(k33 * math.exp(LOG_K33) * SD_K33, rel=1e-12)
        assert m.identified_sigmas[0] == 0.0 and m.identified_values[0] == 1.0
        assert list(m.roots_real) != [z[0] for z in file_at_h["eigenvalues"]]  # a heavier k33 moves the roots
        assert list(m.roots_real) == [z[0] for z in want.to_json_dict()["eigenvalues"]]
        for field, key in (("largest_real_part_sigma", "largest_real_part"), ("damping_ratio_sigma", "damping_ratio"),
                           ("cn_alpha_margin_sigma", "cn_alpha_margin")):
            assert getattr(m, field) == pytest.approx(want.sigma[key], rel=1e-12) and getattr(m, field) > 0.0, field
        assert m.cn_alpha_sigma == 0.0  # k33 does not change dCN/dalpha; the drag scale is known exactly
        assert m.spin_rate == 0.8 and g.spin_rate == 0.0
        # ground level: the system file's, no sigma
        ground = analyze(s, altitude_m=0.0).to_json_dict()
        assert list(g.roots_real) == [z[0] for z in ground["eigenvalues"]]
        assert list(g.identified_parameters) == [] and g.largest_real_part_sigma == -1.0 == g.damping_ratio_sigma
        reports = [json.loads(r.data) for r in h.got["stability/report"]]
        learned = [r for r in reports if "learned_constants" in r]
        assert learned and learned[-1]["learned_constants"]["states"]["log_k33"] == LOG_K33
        # an estimate without learned states: the file's system, no sigma
        h.send(101, names=NAMES[:5], state=[1000.0, 0.0, 0.0, 7.0, 0.0],
               cov=np.diag([4.0, 0.01, 0.01, 0.01, 0.01]).ravel().tolist())
        h.spin_until(lambda: h.got["stability/margins"][-1].header.stamp.sec == 101, "margins of 101")
        m2 = h.got["stability/margins"][-1]
        assert list(m2.roots_real) == [z[0] for z in file_at_h["eigenvalues"]]
        assert m2.largest_real_part_sigma == -1.0 and list(m2.identified_parameters) == []
    finally:
        h.close()


def test_a_bad_covariance_size_is_refused_counted_and_the_last_result_stands(ctx: Any) -> None:
    h = Harness(ctx, **{"learned_constants": True, "learned.apparent_mass": "system"})
    try:
        h.send(200)
        h.spin_until(lambda: len(h.got["stability/margins"]) >= 1, "first margins")
        good = h.got["stability/margins"][-1]
        h.send(201, cov=[0.01] * 63)  # 8 state names need 64
        h.send(202, state=[1000.0, 0.0, 0.0, 7.0, 0.0, 0.0, math.nan, 0.0])
        h.spin_until(lambda: h.node.failures["bad_learned_state"] >= 2, "the refusals counted")
        for _ in range(10):  # the node goes on: nothing new to analyse, nothing published
            h.ex.spin_once(timeout_sec=0.05)
        assert h.got["stability/margins"][-1].header.stamp.sec == 200
        assert h.node.current is not None and h.node.current["learned_constants"]["states"]["log_k33"] == LOG_K33
        assert h.node.last_refused == "bad_learned_state: state: log_k33 is nan"
        status = h.node._status_current()
        values = dict(status.values)
        assert values["failures.bad_learned_state"] == "2"
        h.send(203)  # a good estimate again is analysed
        h.spin_until(lambda: h.got["stability/margins"][-1].header.stamp.sec == 203, "margins of 203")
        assert list(h.got["stability/margins"][-1].roots_real) == list(good.roots_real)
    finally:
        h.close()
