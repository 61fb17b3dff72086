"""Harness of the reliability tests: crafted IMU/baro messages published from the test process.

:class:`Feeder` is a :class:`nodes_harness.Listener` (an rclpy node in this process, on the session's
random ROS_DOMAIN_ID with LOCALHOST discovery) that also publishes ``/imu/data``, ``/baro`` and
``/clock``. It replays core samples (``tests/estimator_data.make_drop``) as ROS messages, stamps
shifted by :data:`EPOCH_S` (so no good message has a zero stamp), at ``rate`` times real time,
publishing ``/clock`` = the stamp before each message, and lets a test put crafted messages
between the good ones.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from nodes_harness import Listener, statuses

from parachute_ros.core.sensors.samples import BaroSample, ImuSample

EPOCH_S = 1000.0  # s added to the drop's stamps (t = 0 would be an unstamped message)
SENSOR_TOPICS = ("/imu/data", "/baro")


def stamp_of(t: float) -> Any:
    from builtin_interfaces.msg import Time

    ns = round(t * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def imu_msg(s: ImuSample, t_offset: float = EPOCH_S, frame: str = "imu_link") -> Any:
    from sensor_msgs.msg import Imu

    m = Imu()
    m.header.stamp = stamp_of(s.t + t_offset)
    m.header.frame_id = frame
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = s.accel
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = s.gyro
    if s.accel_cov is not None:
        m.linear_acceleration_covariance = [float(v) for v in s.accel_cov]
    if s.gyro_cov is not None:
        m.angular_velocity_covariance = [float(v) for v in s.gyro_cov]
    m.orientation_covariance = [-1.0] + [0.0] * 8  # no orientation (the drop has none)
    return m


def baro_msg(s: BaroSample, t_offset: float = EPOCH_S, frame: str = "baro_link") -> Any:
    from sensor_msgs.msg import FluidPressure

    m = FluidPressure()
    m.header.stamp = stamp_of(s.t + t_offset)
    m.header.frame_id = frame
    m.fluid_pressure = float(s.pressure_pa)
    m.variance = float(s.variance_pa2 or 0.0)
    return m


def message_of(s: ImuSample | BaroSample) -> tuple[str, Any]:
    return ("/imu/data", imu_msg(s)) if isinstance(s, ImuSample) else ("/baro", baro_msg(s))


class Feeder(Listener):
    def __init__(self, name: str = "test_feeder", *, depth: int = 1000) -> None:
        super().__init__(name)
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import FluidPressure, Imu

        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = {"/imu/data": self.node.create_publisher(Imu, "/imu/data", qos),
                     "/baro": self.node.create_publisher(FluidPressure, "/baro", qos)}
        self.clock_pub = self.node.create_publisher(Clock, "/clock", QoSProfile(depth=10,
                                                                                reliability=ReliabilityPolicy.RELIABLE))
        self.published = {t: 0 for t in SENSOR_TOPICS}

    def wait_for_node(self, timeout: float = 20.0) -> None:
        """Until the node's input subscriptions have matched our publishers."""
        self.wait_for(lambda: all(p.get_subscription_count() > 0 for p in self.pubs.values()), timeout,
                      "the node's subscriptions")
        time.sleep(0.5)

    def clock(self, t: float) -> None:
        from rosgraph_msgs.msg import Clock

        self.clock_pub.publish(Clock(clock=stamp_of(t)))

    def publish(self, topic: str, msg: Any) -> None:
        self.pubs[topic].publish(msg)
        self.published[topic] += 1

    def replay(self, samples: Sequence[ImuSample | BaroSample], *, rate: float = 1.0, clock: bool = True,
               inject: Callable[[int, ImuSample | BaroSample], Iterable[tuple[str, Any]]] | None = None,
               t_offset: float = EPOCH_S) -> None:
        """Publish ``samples`` in stamp order at ``rate`` x real time; after sample ``i``,
        the (topic, message) pairs ``inject(i, sample)`` returns (crafted messages)."""
        if not samples:
            return
        t0_sample = samples[0].t
        t0_wall = time.monotonic()
        for i, s in enumerate(samples):
            due = t0_wall + (s.t - t0_sample) / rate
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if clock:
                self.clock(s.t + t_offset)
            topic, msg = ("/imu/data", imu_msg(s, t_offset)) if isinstance(s, ImuSample) else (
                "/baro", baro_msg(s, t_offset))
            self.publish(topic, msg)
            if inject is not None:
                for topic, msg in inject(i, s):
                    self.publish(topic, msg)

    # ---- reading the node's outputs ------------------------------------------------------
    def filter_statuses(self) -> list[dict[str, Any]]:
        return statuses(self.get("/diagnostics"), "descent_estimator: Filter")

    def last_filter(self) -> dict[str, Any]:
        f = self.filter_statuses()
        return f[-1] if f else {"level": -1, "message": "", "values": {}}

    def value(self, key: str, default: float = 0.0) -> float:
        v = self.last_filter()["values"].get(key)
        return default if v is None else float(v)

    def wait_value(self, key: str, at_least: float, timeout: float = 10.0) -> None:
        self.wait_for(lambda: self.value(key) >= at_least, timeout, f"{key} >= {at_least} in the diagnostics")

    def settle(self, topic: str = "/estimate/odometry", quiet_s: float = 1.0, timeout: float = 30.0) -> None:
        """Until ``topic`` has received nothing new for ``quiet_s`` (the node drained its queue)."""
        deadline = time.monotonic() + timeout
        n, since = len(self.get(topic)), time.monotonic()
        while time.monotonic() < deadline:
            time.sleep(0.1)
            m = len(self.get(topic))
            if m != n:
                n, since = m, time.monotonic()
            elif time.monotonic() - since >= quiet_s:
                return
        raise TimeoutError(f"{topic} still receiving after {timeout} s")


def odometry_is_finite(m: Any) -> bool:
    p, tw = m.pose.pose, m.twist.twist
    values = [p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z,
              p.orientation.w, tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z,
              *m.pose.covariance, *m.twist.covariance]
    return all(math.isfinite(float(v)) for v in values)


