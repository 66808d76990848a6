"""The pure planning core: scene model, geometry, planners, plan checker. Never imports rclpy."""
