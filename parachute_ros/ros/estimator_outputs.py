"""What ``descent_estimator`` publishes for an estimate, and how often (msg_docs/topics.md).

* ``estimate/odometry`` (``nav_msgs/Odometry``): every estimate, or at most
  ``node.output_rate_hz`` in measurement time (at least 1 / rate apart);
* ``estimate`` (``parachute_ros_interfaces/DescentEstimate``) and the ``odom -> base_link``
  transform on ``/tf`` (``node.publish_tf``, when ``tf2_msgs`` is importable): with the first
  odometry at least ``SPACING / node.estimate_rate_hz`` of measurement time after the last ones;
* ``estimate/markers`` (``visualization_msgs/MarkerArray``, :mod:`.markers`): likewise at most
  ``node.marker_rate_hz`` (0: none).

Every message of one estimate carries the stamp of the measurement that produced it; the
transform equals the odometry pose of that stamp.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from nav_msgs.msg import Odometry
from parachute_ros_interfaces.msg import DescentEstimate
from visualization_msgs.msg import MarkerArray

from parachute_ros.core.estimation3d.spatial_estimate import SpatialEstimate
from parachute_ros.ros import conversions as cv
from parachute_ros.ros.estimate_message import FilterState, descent_estimate, spatial_descent_estimate
from parachute_ros.ros.markers import MarkerSet
from parachute_ros.ros.runtime import log, reliable

ESTIMATE_TOPIC = "estimate"
MARKERS_TOPIC = "estimate/markers"
TF_TOPIC = "/tf"
# the throttled outputs go out once SPACING / rate of measurement time has passed since the last
# ones (0.9: IMU stamp jitter would otherwise skip to the next sample: 50 Hz from a 100 Hz IMU)
SPACING = 0.9
TF_QOS_DEPTH = 100  # tf2_ros's /tf publisher: RELIABLE, KEEP_LAST(100), VOLATILE

if TYPE_CHECKING:
    from parachute_ros.ros.descent_estimator import DescentEstimatorNode


def tf_message_type() -> Any:
    """``tf2_msgs.msg.TFMessage``, or None when tf2_msgs is not installed (no TF published)."""
    try:
        return importlib.import_module("tf2_msgs.msg").TFMessage
    except ImportError:
        return None


class Throttle:
    """True at most once per ``spacing / rate`` of measurement time (rate 0: always)."""

    def __init__(self, spacing: float = SPACING) -> None:
        self.spacing = spacing
        self.last_t: float | None = None

    def due(self, t: float, rate_hz: float) -> bool:
        if (rate_hz > 0.0 and self.last_t is not None
                and 0.0 <= t - self.last_t < self.spacing / rate_hz - 1e-9):  # stamps that went back: publish
            return False
        self.last_t = t
        return True

    def clear(self) -> None:
        self.last_t = None


class EstimateOutputs:
    """Publishers of the estimate; :meth:`publish` is called for every finite estimate."""

    def __init__(self, node: DescentEstimatorNode, qos_depth: int) -> None:
        self.node = node
        qos = reliable(qos_depth)
        self.pub_odom = node.create_publisher(Odometry, cv.ODOMETRY_TOPIC, qos)
        self.pub_estimate = node.create_publisher(DescentEstimate, ESTIMATE_TOPIC, qos)
        self.pub_markers = node.create_publisher(MarkerArray, MARKERS_TOPIC, reliable(10))
        tf_type = tf_message_type()
        self.tf_type = tf_type
        self.pub_tf = node.create_publisher(tf_type, TF_TOPIC, reliable(TF_QOS_DEPTH)) if tf_type else None
        if tf_type is None and node.p["node.publish_tf"]:
            log(node).warning("node.publish_tf: tf2_msgs is not installed, no transform is published")
        self._odom = Odometry()  # filled and published per estimate (publish copies it)
        self._estimate = DescentEstimate()
        self.markers = MarkerSet(node.system)
        self.odom_throttle, self.estimate_throttle, self.marker_throttle = Throttle(1.0), Throttle(), Throttle()
        self.resets = 0
        self.counts = {"odometry": 0, "estimate": 0, "tf": 0, "markers": 0}

    def clear(self) -> None:
        for t in (self.odom_throttle, self.estimate_throttle, self.marker_throttle):
            t.clear()

    def publish(self, est: Any, stamp: Any) -> bool:
        """Publish what is due for ``est``; False when the odometry rate limit skipped it."""
        node, p = self.node, self.node.p
        if est.source == "init":  # a reset happened before: the count changes only then
            self.resets = int(node.totals.merged(node.estimator.health())["resets"])
        if not self.odom_throttle.due(est.t, p.number("node.output_rate_hz")):
            return False
        world, child = p.text("node.world_frame"), p.text("node.child_frame")
        spatial = isinstance(est, SpatialEstimate)
        odom = (cv.spatial_odometry if spatial else cv.odometry)(est, stamp, world_frame=world, child_frame=child,
                                                                 msg=self._odom)
        self.pub_odom.publish(odom)
        self.counts["odometry"] += 1
        if self.estimate_throttle.due(est.t, p.number("node.estimate_rate_hz")):
            filt = node.estimator
            state = FilterState(filt.layout.names, filt.x, filt.P)
            if spatial:
                msg = spatial_descent_estimate(est, stamp, world_frame=world, child_frame=child,
                                               system_name=node.system.name, state=state, resets=self.resets,
                                               msg=self._estimate)
            else:
                msg = descent_estimate(est, stamp, world_frame=world, child_frame=child,
                                       system_name=node.system.name, mode=node.cfg.mode, state=state,
                                       resets=self.resets, msg=self._estimate)
            self.pub_estimate.publish(msg)
            self.counts["estimate"] += 1
            if self.pub_tf is not None and p["node.publish_tf"]:
                self.pub_tf.publish(self.tf_type(transforms=[cv.transform(odom)]))
                self.counts["tf"] += 1
        marker_rate = p.number("node.marker_rate_hz")
        if marker_rate > 0.0 and self.marker_throttle.due(est.t, marker_rate):
            self.pub_markers.publish(self.markers.array(stamp, child, u=float(est.u), w=float(est.w)))
            self.counts["markers"] += 1
        return True
