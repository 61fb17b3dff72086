"""``foxglove_server``: a live Foxglove dashboard without foxglove_bridge.

Run: ``python -m parachute_ros.ros.foxglove_server [--ros-args -p port:=8765 -p host:=127.0.0.1]``
or ``parachute-ros up --foxglove [PORT]``. Open it in the Foxglove app: *Open connection* ->
*Foxglove WebSocket* -> ``ws://localhost:8765``, then import ``config/foxglove_layout.json``.

A node that subscribes to the pipeline's topics (the estimates, the stability margins,
``/diagnostics`` and the sensor inputs ``/imu/data`` and ``/baro``) and serves each on a Foxglove
WebSocket server (protocol ``foxglove.websocket.v1``, the ``foxglove-sdk`` package, extra
``foxglove``) as a JSON channel of the same name, schema name = the ROS type, message =
:func:`.json_messages.to_json` of the ROS message, log time = its header stamp (receive time
without one). ``/imu/data``, ``/baro`` and ``/estimate/odometry`` (hundreds of messages per second)
are forwarded at most ``fast_topics_rate_hz`` (wall clock; 0: all), everything else as published.
Nothing is computed here: the values are the node's, bit for bit.
"""

from __future__ import annotations

import functools
import json
import sys
import time
from typing import Any

from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

from parachute_ros.bag.qos import message_class
from parachute_ros.core.errors import ConfigError
from parachute_ros.ros.json_messages import json_schema, stamp_ns, to_json
from parachute_ros.ros.launcher import output_types
from parachute_ros.ros.params import Guard, Spec, Values, declare
from parachute_ros.ros.runtime import log, reliable, run_node

INPUT_TYPES = {"/imu/data": "sensor_msgs/msg/Imu", "/baro": "sensor_msgs/msg/FluidPressure"}
FAST_TOPICS = ("/imu/data", "/baro", "/estimate/odometry")
SPECS = (
    Spec("host", "127.0.0.1", "address the WebSocket server listens on (0.0.0.0: every interface)", read_only=True),
    Spec("port", 8765, "WebSocket port (0: any free port, logged)", (0, 65535), read_only=True),
    Spec("fast_topics_rate_hz", 50.0, "most messages per second forwarded of /imu/data, /baro and "
         "/estimate/odometry, wall clock (0: all)", (0.0, 10000.0)),
)


def served_topics() -> dict[str, str]:
    """Topic -> ROS message type of everything the dashboard serves."""
    return {**output_types(), **INPUT_TYPES}


class FoxgloveServerNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("foxglove_server", **kwargs)
        import foxglove

        self.p = Values(declare(self, SPECS))
        self._guard = Guard(self, SPECS, lambda _changes: None, self.p.update)
        try:
            self.server = foxglove.start_server(name="parachute_ros", host=self.p.text("host"),
                                                port=self.p.integer("port"))
        except Exception as err:  # address in use, bad host
            raise ConfigError(f"cannot serve on {self.p.text('host')}:{self.p.integer('port')}: {err}") from err
        self.port = int(self.server.port)
        self.channels: dict[str, Any] = {}
        self.forwarded: dict[str, int] = {}
        self._last_wall: dict[str, float] = {}
        for topic, msgtype in served_topics().items():
            cls = message_class(msgtype)
            schema = foxglove.Schema(name=msgtype, encoding="jsonschema",
                                     data=json.dumps(json_schema(cls)).encode())
            self.channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding="json")
            self.forwarded[topic] = 0
            qos = qos_profile_sensor_data if topic in INPUT_TYPES else reliable(200)
            self.create_subscription(cls, topic, functools.partial(self._on_msg, topic), qos)
        log(self).info(f"Foxglove WebSocket server on ws://{self.p.text('host')}:{self.port} "
                       f"({len(self.channels)} channels); open it in Foxglove: Open connection -> "
                       f"Foxglove WebSocket -> ws://localhost:{self.port}")

    def _on_msg(self, topic: str, msg: Any) -> None:
        try:
            rate = self.p.number("fast_topics_rate_hz")
            if rate > 0.0 and topic in FAST_TOPICS:
                wall = time.monotonic()
                if wall - self._last_wall.get(topic, -1e9) < 1.0 / rate:
                    return
                self._last_wall[topic] = wall
            self.channels[topic].log(to_json(msg), log_time=stamp_ns(msg) or time.time_ns())
            self.forwarded[topic] += 1
        except Exception as err:  # never die on a message
            log(self).error(f"forwarding {topic} failed: {type(err).__name__}: {err}", throttle_duration_sec=5.0)

    def destroy_node(self) -> None:
        try:
            self.server.stop()
        finally:
            super().destroy_node()  # type: ignore[no-untyped-call]


def main(args: list[str] | None = None) -> int:
    return run_node(FoxgloveServerNode, "foxglove_server", args)


if __name__ == "__main__":
    sys.exit(main())
