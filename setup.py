"""ament_python package segman_ros; also installs with plain pip into the project's venv."""
import re
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "segman_ros"
# package.xml is the one place of the version (ament's convention); the metadata follows it.
VERSION = re.search(r"<version>\s*([^<\s]+)\s*</version>",
                    (Path(__file__).resolve().parent / "package.xml").read_text()).group(1)

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/scenes", glob("config/scenes/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="segman_ros team",
    maintainer_email="segman-ros@example.invalid",
    description="SeGMan sequential and guided manipulation planner as a ROS 2 node.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "segman = segman_ros.cli.main:main",
            "segman_planner = segman_ros.ros.node:main",
        ],
    },
)
