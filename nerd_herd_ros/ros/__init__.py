"""ROS 2 glue shared by the adapter nodes and the CLI (the only ROS code under nerd_herd_ros/)."""
