"""Both nodes of parachute_ros: ``ros2 launch parachute_ros parachute.launch.py [arg:=value ...]``.

Arguments (``ros2 launch parachute_ros parachute.launch.py --show-args``):

* ``namespace`` (''): namespace of both nodes and of their relative topics;
* ``use_sim_time`` (false): follow ``/clock`` (e.g. ``ros2 bag play --clock`` or ``parachute-ros play``);
* ``system`` ('default'): system YAML file or preset name of the installed ``config/systems``;
* ``model`` ('pitch_plane'): the estimator's filter, ``pitch_plane`` or ``spatial`` (the 3-D
  quaternion UKF for stores that spin and cone; parameter ``node.model``);
* ``estimator_params``, ``estimator_node_params``, ``stability_params``: parameter files, by default
  ``config/estimator.yaml``, ``config/estimator_node.yaml``, ``config/stability.yaml`` of the
  installed share (``share/parachute_ros/config``);
* ``imu_topic`` ('imu/data'), ``baro_topic`` ('baro'): remaps of the estimator's inputs;
* ``estimate_topic`` ('estimate'): the DescentEstimate topic (both nodes are remapped, so the
  stability node keeps following the estimator);
* ``log_level`` ('info').

Topics, parameters and frames: msg_docs/topics.md.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = "parachute_ros"


def _config(name: str) -> PathJoinSubstitution:
    return PathJoinSubstitution([FindPackageShare(PACKAGE), "config", name])


ARGUMENTS = (
    ("namespace", "", "namespace of both nodes"),
    ("use_sim_time", "false", "follow /clock"),
    ("system", "default", "system YAML file or preset name in the installed config/systems"),
    ("model", "pitch_plane", "the estimator's filter: pitch_plane or spatial (3-D, spinning stores)"),
    ("estimator_params", _config("estimator.yaml"), "the filter's parameter file"),
    ("estimator_node_params", _config("estimator_node.yaml"), "the estimator node's parameter file"),
    ("stability_params", _config("stability.yaml"), "the stability node's parameter file"),
    ("imu_topic", "imu/data", "sensor_msgs/Imu input of the estimator"),
    ("baro_topic", "baro", "sensor_msgs/FluidPressure input of the estimator"),
    ("estimate_topic", "estimate", "parachute_ros_interfaces/DescentEstimate topic"),
    ("log_level", "info", "log level of both nodes"),
)


def generate_launch_description() -> LaunchDescription:
    arg = LaunchConfiguration
    common = {"use_sim_time": arg("use_sim_time"), "system": arg("system")}
    ros_args = ["--log-level", arg("log_level")]
    estimator = Node(
        package=PACKAGE, executable="descent_estimator", name="descent_estimator", namespace=arg("namespace"),
        parameters=[arg("estimator_params"), arg("estimator_node_params"), common, {"node.model": arg("model")}],
        remappings=[("imu/data", arg("imu_topic")), ("baro", arg("baro_topic")),
                    ("estimate", arg("estimate_topic"))],
        ros_arguments=ros_args, output="screen")
    stability = Node(
        package=PACKAGE, executable="stability_margins", name="stability_margins", namespace=arg("namespace"),
        parameters=[arg("stability_params"), common],
        remappings=[("estimate", arg("estimate_topic"))],
        ros_arguments=ros_args, output="screen")
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text) for name, default, text in ARGUMENTS),
        estimator, stability])
