"""adapter_node: a standard ROS mobile base (TurtleBot3-class) on the nerd_herd topic contract."""
