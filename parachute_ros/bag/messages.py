"""The Jazzy typestore, message builders and the QoS profiles recorded in our bags.

Messages are built with the ``rosbags`` typestore for ROS 2 Jazzy (``Stores.ROS2_JAZZY``) and
serialized to CDR (little endian, with the 4-byte encapsulation header, exactly what rmw hands to
``rosbag2`` and what ``Publisher.publish(bytes)`` accepts).

QoS written to the bag metadata (``offered_qos_profiles``): RELIABLE, KEEP_LAST, VOLATILE. A
reliable publisher matches both reliable and best-effort subscribers, so a bag played with its
recorded QoS reaches a sensor-data (best-effort) subscriber as well as a reliable one.

The typestore also knows the types of ``parachute_ros_interfaces`` (``DescentEstimate``,
``StabilityMargins``), registered from the package's own ``.msg`` text (``get_types_from_msg``),
so bags written and read here carry them with their definitions. The text is looked up (first
found) in: ``$PARACHUTE_ROS_INTERFACES_SHARE`` (a ``share/parachute_ros_interfaces`` folder);
the ament index (``ament_index_python``, optional: the ``AMENT_PREFIX_PATH`` of a ROS
environment); ``<sys.prefix>/share/parachute_ros_interfaces`` (built into a venv by
``tools/build_interfaces.py``); the source tree's ``parachute_ros_interfaces/`` next to the
Python package. Without any, the two types are unknown to the typestore (``interface_share()``
is None) and everything else works.
"""

from __future__ import annotations

import os
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

IMU = "sensor_msgs/msg/Imu"
FLUID_PRESSURE = "sensor_msgs/msg/FluidPressure"
ODOMETRY = "nav_msgs/msg/Odometry"
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
NAV_SAT_FIX = "sensor_msgs/msg/NavSatFix"
STRING = "std_msgs/msg/String"
CLOCK = "rosgraph_msgs/msg/Clock"
INTERFACES = "parachute_ros_interfaces"
DESCENT_ESTIMATE = "parachute_ros_interfaces/msg/DescentEstimate"
STABILITY_MARGINS = "parachute_ros_interfaces/msg/StabilityMargins"

_ZERO = QosTime(sec=0, nsec=0)
_INFINITE = QosTime(sec=9223372036, nsec=854775807)  # rmw's "infinite" duration, as rosbag2 stores it


def _ament_share(package: str) -> Path | None:
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:  # no ROS installed: the other places are searched
        return None
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, OSError, ValueError):  # not indexed, or AMENT_PREFIX_PATH unset
        return None


def interface_share() -> Path | None:
    """The ``share/parachute_ros_interfaces`` folder whose ``msg/*.msg`` the typestore registers
    (search order in the module docstring), or None."""
    env = os.environ.get("PARACHUTE_ROS_INTERFACES_SHARE")
    candidates = [Path(env)] if env else []
    candidates += [c for c in (_ament_share(INTERFACES),) if c is not None]
    candidates += [Path(sys.prefix) / "share" / INTERFACES, Path(__file__).resolve().parents[2] / INTERFACES]
    return next((c for c in candidates if (c / "msg" / "DescentEstimate.msg").is_file()), None)


@lru_cache(maxsize=1)
def typestore() -> Any:
    """The rosbags typestore of ROS 2 Jazzy with the parachute_ros_interfaces messages (cached)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    share = interface_share()
    if share is not None:
        types: dict[str, Any] = {}
        for path in sorted((share / "msg").glob("*.msg")):
            types.update(get_types_from_msg(path.read_text(), f"{INTERFACES}/msg/{path.stem}"))
        store.register(types)
    return store


def reliable_qos(depth: int = 100) -> Qos:
    """RELIABLE / KEEP_LAST(depth) / VOLATILE, as recorded in the bags we write."""
    return Qos(history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE,
               durability=QosDurability.VOLATILE, deadline=_INFINITE, lifespan=_INFINITE,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_INFINITE,
               avoid_ros_namespace_conventions=False)


def stamp(ns: int) -> Any:
    """builtin_interfaces/msg/Time from integer nanoseconds."""
    t = typestore().types["builtin_interfaces/msg/Time"]
    return t(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def header(ns: int, frame_id: str) -> Any:
    return typestore().types["std_msgs/msg/Header"](stamp=stamp(ns), frame_id=frame_id)


def _vec(x: float, y: float, z: float) -> Any:
    return typestore().types["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def _quat(q: tuple[float, float, float, float]) -> Any:
    return typestore().types["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])


def _cov(values: Any, n: int) -> np.ndarray[Any, np.dtype[np.float64]]:
    out = np.zeros(n, dtype=np.float64)
    if values is not None:
        out[:] = np.asarray(values, dtype=np.float64).ravel()
    return out


def imu_message(ns: int, frame_id: str, *, accel: tuple[float, float, float] = (0.0, 0.0, 0.0),
                gyro: tuple[float, float, float] = (0.0, 0.0, 0.0), accel_cov: Any = None,
                gyro_cov: Any = None, orientation: tuple[float, float, float, float] | None = None,
                orientation_cov: Any = None) -> Any:
    """sensor_msgs/Imu; ``orientation=None`` marks it as not provided (covariance[0] = -1)."""
    t = typestore().types
    o_cov = _cov(orientation_cov, 9)
    if orientation is None:
        orientation, o_cov = (0.0, 0.0, 0.0, 1.0), np.zeros(9)
        o_cov[0] = -1.0
    return t[IMU](header=header(ns, frame_id), orientation=_quat(orientation), orientation_covariance=o_cov,
                  angular_velocity=_vec(*gyro), angular_velocity_covariance=_cov(gyro_cov, 9),
                  linear_acceleration=_vec(*accel), linear_acceleration_covariance=_cov(accel_cov, 9))


def fluid_pressure_message(ns: int, frame_id: str, pressure_pa: float = 0.0, variance_pa2: float = 0.0) -> Any:
    return typestore().types[FLUID_PRESSURE](header=header(ns, frame_id), fluid_pressure=float(pressure_pa),
                                            variance=float(variance_pa2))


def vector3_stamped_message(ns: int, frame_id: str, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Any:
    return typestore().types[VECTOR3_STAMPED](header=header(ns, frame_id), vector=_vec(x, y, z))


def odometry_message(ns: int, frame_id: str, child_frame_id: str) -> Any:
    """nav_msgs/Odometry with zero pose, twist and covariances (a template for :mod:`.cdr`)."""
    t = typestore().types
    pose = t["geometry_msgs/msg/PoseWithCovariance"](
        pose=t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                                         orientation=_quat((0.0, 0.0, 0.0, 1.0))),
        covariance=np.zeros(36))
    twist = t["geometry_msgs/msg/TwistWithCovariance"](
        twist=t["geometry_msgs/msg/Twist"](linear=_vec(0, 0, 0), angular=_vec(0, 0, 0)), covariance=np.zeros(36))
    return t[ODOMETRY](header=header(ns, frame_id), child_frame_id=child_frame_id, pose=pose, twist=twist)


def nav_sat_fix_message(ns: int, frame_id: str, *, latitude: float, longitude: float, altitude: float,
                        status: int = 0) -> Any:
    """sensor_msgs/NavSatFix, GPS service, covariance type unknown."""
    t = typestore().types
    st = t["sensor_msgs/msg/NavSatStatus"](status=status, service=1)
    return t[NAV_SAT_FIX](header=header(ns, frame_id), status=st, latitude=float(latitude),
                          longitude=float(longitude), altitude=float(altitude), position_covariance=np.zeros(9),
                          position_covariance_type=0)


def string_message(text: str) -> Any:
    return typestore().types[STRING](data=text)


def serialize(msg: Any) -> bytes:
    """CDR bytes (with encapsulation header) of a typestore message."""
    return bytes(typestore().serialize_cdr(msg, msg.__msgtype__))


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    return typestore().deserialize_cdr(data, msgtype)
