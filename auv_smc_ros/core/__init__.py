"""Pure numerical core: numpy only, never rclpy."""
