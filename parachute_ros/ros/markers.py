"""``visualization_msgs/MarkerArray`` of the estimated system for RViz and Foxglove's 3-D panel.

The markers are drawn in the child frame (``base_link``: the model origin O, FLU axes with z up
along the symmetry axis towards the canopy) with ``frame_locked``, so the viewer places them
with the ``odom -> base_link`` transform on ``/tf`` (``node.publish_tf``): the drawing takes the
estimated altitude and attitude from the transform. Positions along the axis are the system
file's geometry (:class:`parachute_ros.core.model.system.System`, body z measured from O towards the
store; the child frame's z is its negative):

====  =========  ===================================================================================
id    type       what
====  =========  ===================================================================================
0     SPHERE     canopy: an ellipsoid of the nominal diameter D and height D/2 above the mouth plane
1     LINE_LIST  rigging lines: 8 lines from the skirt (mouth diameter) to the confluence point
2     CUBE       store: a STORE_SIZE_M cube at the store's centre of gravity
3     ARROW      velocity of O in the child frame, (u, 0, -w) m/s drawn as metres (1 s of travel)
====  =========  ===================================================================================

Namespace ``parachute``; lifetime 0 (each array replaces the previous one: same ids).
"""

from __future__ import annotations

import math
from typing import Any

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

NAMESPACE = "parachute"
STORE_SIZE_M = 0.4  # edge of the store cube, m (the system file has no store dimensions)
N_LINES = 8
CANOPY, LINES, STORE, VELOCITY = 0, 1, 2, 3


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


class MarkerSet:
    """The static geometry of a system, and the array for one estimate."""

    def __init__(self, system: Any) -> None:
        mouth = float(system.origin_m)  # child-frame z of the mouth plane (body z = -origin_m)
        d = float(system.canopy.diameter_m)
        r = float(system.canopy.mouth_diameter_m) / 2.0
        self.canopy_z = mouth + d / 4.0
        self.canopy_scale = (d, d, d / 2.0)
        self.confluence_z = -(system.confluence_m - system.origin_m)
        self.store_z = -float(system.z_store)
        self.skirt = [(r * math.cos(2 * math.pi * k / N_LINES), r * math.sin(2 * math.pi * k / N_LINES), mouth)
                      for k in range(N_LINES)]
        self._cached: tuple[str, MarkerArray] | None = None

    def _marker(self, mid: int, kind: int, stamp: Time, frame: str, color: ColorRGBA) -> Marker:
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = frame
        m.ns, m.id, m.type, m.action = NAMESPACE, mid, kind, Marker.ADD
        m.pose.orientation.w = 1.0
        m.color = color
        m.frame_locked = True
        return m

    def _build(self, frame: str) -> MarkerArray:
        stamp = Time()
        canopy = self._marker(CANOPY, Marker.SPHERE, stamp, frame, _color(0.95, 0.45, 0.1, 0.8))
        canopy.pose.position.z = self.canopy_z
        canopy.scale.x, canopy.scale.y, canopy.scale.z = self.canopy_scale
        lines = self._marker(LINES, Marker.LINE_LIST, stamp, frame, _color(0.9, 0.9, 0.9))
        lines.scale.x = 0.02  # line width, m
        apex = Point(x=0.0, y=0.0, z=self.confluence_z)
        for x, y, z in self.skirt:
            lines.points.extend([Point(x=x, y=y, z=z), apex])
        store = self._marker(STORE, Marker.CUBE, stamp, frame, _color(0.2, 0.4, 0.9))
        store.pose.position.z = self.store_z
        store.scale.x = store.scale.y = store.scale.z = STORE_SIZE_M
        arrow = self._marker(VELOCITY, Marker.ARROW, stamp, frame, _color(0.1, 0.9, 0.2))
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.08, 0.16, 0.2  # shaft, head diameter, head length
        arrow.points = [Point(x=0.0, y=0.0, z=0.0), Point()]
        return MarkerArray(markers=[canopy, lines, store, arrow])

    def array(self, stamp: Time, frame: str, *, u: float, w: float) -> MarkerArray:
        """Markers in ``frame`` (the child frame) for the body velocity (u, w) of O, m/s. The array
        is built once per frame and updated in place (publishing copies it)."""
        if self._cached is None or self._cached[0] != frame:
            self._cached = (frame, self._build(frame))
        arr = self._cached[1]
        for m in arr.markers:
            m.header.stamp = stamp
        tip = arr.markers[VELOCITY].points[1]
        tip.x, tip.y, tip.z = float(u), 0.0, -float(w)
        return arr
