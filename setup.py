"""Build script for nerd_herd_ros (ament_python).

The same file serves ``colcon build`` (which runs ``setup.py`` itself and uses
the ``[develop]``/``[install]`` sections of setup.cfg to put the executables in
``lib/nerd_herd_ros`` where ``ros2 run`` looks) and plain ``pip install``.
rclpy and the message packages are deliberately not in ``install_requires``:
on a ROS 2 Jazzy machine they come from apt, elsewhere from
``requirements-ros.txt``.
"""

from glob import glob

from setuptools import find_packages, setup

package_name = "nerd_herd_ros"

setup(
    name=package_name,
    version="0.1.0",
    description="Mataric 1994 robot fleets, behaviors and learning: a ROS-free core with rclpy adapter nodes",
    license="Apache-2.0",
    maintainer="nerd_herd_ros developers",
    maintainer_email="nerd-herd@example.org",
    python_requires=">=3.10",
    packages=find_packages(exclude=["test", "test.*", "build*", "install*", "log*"]),
    package_data={package_name: ["config/*.yaml", "config/*/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # glob() of a missing or empty folder is [], which setuptools accepts.
        ("share/" + package_name + "/config", sorted(glob("config/*.yaml"))),
        ("share/" + package_name + "/config/behaviors", sorted(glob("config/behaviors/*.yaml"))),
        ("share/" + package_name + "/launch", sorted(glob("launch/*.py"))),
    ],
    install_requires=[
        "numpy",
        "numba>=0.57",
        "pymunk>=7",
        "pyyaml",
        "scipy",
        "matplotlib",
        "mcap",
        "mcap-ros2-support>=0.5",
        "pillow",
    ],
    extras_require={
        "test": [
            "pytest",
            "ruff",
            "rosbags",
            "colcon-common-extensions",
            "ros-jazzy-ament-package",
        ],
    },
    zip_safe=False,
    entry_points={
        "console_scripts": [
            "sim_node = sim_node.node:main",
            "behavior_node = behavior_node.node:main",
            "learner_node = learner_node.node:main",
            "adapter_node = adapter_node.node:main",
            "nerd_herd = nerd_herd_ros.cli:console",
        ],
    },
)
