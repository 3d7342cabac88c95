"""LeRobot teleoperator types of this plugin."""
