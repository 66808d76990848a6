"""The thin rclpy layer over the core: node, message conversions, bag recording."""
