"""Start the SeGMan planning node with its parameter file, for full ROS 2 installs:

    ros2 launch segman_ros segman_planner.launch.py
    ros2 launch segman_ros segman_planner.launch.py params_file:=/path/to/my.yaml

Runs the ``segman_planner`` executable of package ``segman_ros`` as node ``segman_planner`` with
``config/segman.yaml`` from the package's share directory (installed there by setup.py; in the
project's .venv, tools/setup.sh links it). DDS settings come from the environment the launch runs
in: source tools/setup_env.sh (or your own ROS set-up) first.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

PACKAGE = "segman_ros"
EXECUTABLE = "segman_planner"
NODE_NAME = "segman_planner"        # the key of config/segman.yaml
PARAMS_FILE = os.path.join("config", "segman.yaml")


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory(PACKAGE), PARAMS_FILE)
    params_file = LaunchConfiguration("params_file")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="node parameters (YAML, key segman_planner)"),
        Node(
            package=PACKAGE,
            executable=EXECUTABLE,
            name=NODE_NAME,
            parameters=[params_file],
            output="screen",
            emulate_tty=True,
        ),
    ])
