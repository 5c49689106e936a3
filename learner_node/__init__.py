"""learner_node: one robot's behavior-selection learner (thesis chapter 8) as a ROS 2 node."""
