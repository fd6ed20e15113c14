"""ROS 2 nodes of tether_sim."""
