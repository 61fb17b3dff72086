"""ROS-free input logic: arrival ordering, late barometer samples, batching, stamp jumps."""
