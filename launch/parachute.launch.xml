<!-- XML twin of parachute.launch.py: ros2 launch parachute_ros parachute.launch.xml [arg:=value ...]
     (same arguments, defaults and nodes; reference: msg_docs/topics.md) -->
<launch>
  <arg name="namespace" default="" description="namespace of both nodes"/>
  <arg name="use_sim_time" default="false" description="follow /clock"/>
  <arg name="system" default="default" description="system YAML file or preset name in the installed config/systems"/>
  <arg name="model" default="pitch_plane" description="the estimator's filter: pitch_plane or spatial (3-D, spinning stores)"/>
  <arg name="estimator_params" default="$(find-pkg-share parachute_ros)/config/estimator.yaml" description="the filter's parameter file"/>
  <arg name="estimator_node_params" default="$(find-pkg-share parachute_ros)/config/estimator_node.yaml" description="the estimator node's parameter file"/>
  <arg name="stability_params" default="$(find-pkg-share parachute_ros)/config/stability.yaml" description="the stability node's parameter file"/>
  <arg name="imu_topic" default="imu/data" description="sensor_msgs/Imu input of the estimator"/>
  <arg name="baro_topic" default="baro" description="sensor_msgs/FluidPressure input of the estimator"/>
  <arg name="estimate_topic" default="estimate" description="parachute_ros_interfaces/DescentEstimate topic"/>
  <arg name="log_level" default="info" description="log level of both nodes"/>

  <node pkg="parachute_ros" exec="descent_estimator" name="descent_estimator" namespace="$(var namespace)"
        output="screen" ros_args="--log-level $(var log_level)">
    <param from="$(var estimator_params)"/>
    <param from="$(var estimator_node_params)"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
    <param name="system" value="$(var system)"/>
    <param name="node.model" value="$(var model)"/>
    <remap from="imu/data" to="$(var imu_topic)"/>
    <remap from="baro" to="$(var baro_topic)"/>
    <remap from="estimate" to="$(var estimate_topic)"/>
  </node>

  <node pkg="parachute_ros" exec="stability_margins" name="stability_margins" namespace="$(var namespace)"
        output="screen" ros_args="--log-level $(var log_level)">
    <param from="$(var stability_params)"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
    <param name="system" value="$(var system)"/>
    <remap from="estimate" to="$(var estimate_topic)"/>
  </node>
</launch>
