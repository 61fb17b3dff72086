<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <!-- For the tests only: the message of ROS 2's tf2_msgs (geometry2, Jazzy), which has no PyPI
       wheel. tools/build_interfaces.py builds it into the test venv; a ROS 2 install provides the
       real package (with its services and actions), which this one must never shadow there. -->
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>tf2_msgs/TFMessage only (upstream geometry2/tf2_msgs/msg/TFMessage.msg), for the tests of parachute_ros.</description>
  <maintainer email="parachute-ros@example.org">parachute_ros developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
