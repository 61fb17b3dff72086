"""ROS-free input logic of the live node: arrival ordering, late barometer samples, batching."""
