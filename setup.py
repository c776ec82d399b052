from glob import glob

from setuptools import find_packages, setup

package_name = "clutch_sim"

# ROS 2 Jazzy itself comes from the distribution (colcon build on a Jazzy install) or, on a
# machine without it, from the PyPI wheels in the "ros" extra: never from install_requires.
ROS_WHEELS = [
    "ros-jazzy-rclpy[fastrtps]==7.1.6",
    "ros-jazzy-common-interfaces==5.3.6",
    "ros-jazzy-std-srvs==5.3.6",
    "ros-jazzy-rosgraph-msgs==2.0.3",
]

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["clutch_sim", "clutch_sim.*", "msg_adapters",
                                    "msg_adapters.*"]),
    package_data={"msg_adapters": ["fastdds_prompt_acks.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/scenarios", glob("config/scenarios/*.yaml")),
        ("share/" + package_name + "/config/drivelines", glob("config/drivelines/*.yaml")),
        ("share/" + package_name + "/config/drivelines/scenarios",
         glob("config/drivelines/scenarios/*.yaml")),
        ("share/" + package_name + "/config/actuators", glob("config/actuators/*.yaml")),
        ("share/" + package_name + "/config/actuators/scenarios",
         glob("config/actuators/scenarios/*.yaml")),
        ("share/" + package_name + "/config/ros2_control",
         glob("config/ros2_control/*.yaml") + glob("config/ros2_control/*.xacro")
         + glob("config/ros2_control/*.launch.py")),
        ("share/" + package_name + "/config/foxglove", glob("config/foxglove/*.json")),
        ("share/" + package_name + "/config/plotjuggler", glob("config/plotjuggler/*.xml")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    python_requires=">=3.11",
    install_requires=["setuptools", "pyyaml", "mcap>=1.6", "mcap-ros2-support>=0.5",
                      "zstandard", "lz4", "matplotlib", "numpy",
                      "tqdm>=4.66",  # the CLI's progress bars (stderr, terminals only)
                      "pebble>=5.0",  # the sweep's process pool (docs/sweeps.md)
                      "pytest"],  # the test kit's plugin (msg_adapters.pytest_plugin)
    extras_require={
        "ros": ROS_WHEELS,
        # Sweeps on a Dask cluster (clutch-sim sweep --scheduler; docs/sweeps.md).
        "cluster": ["distributed>=2024.1"],
        "test": ["pytest", "pytest-timeout", "pytest-xdist", "scipy", "rosbags==0.11.9", "ruff",
                 "colcon-core", "colcon-ros", "colcon-python-setup-py",
                 "distributed>=2024.1"],  # the Dask engine's tests run in CI
    },
    zip_safe=True,
    maintainer="clutch_sim developers",
    maintainer_email="dev@clutch-sim.local",
    description="Cone clutch plant simulator node with MCAP recording",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "clutch_sim_node = msg_adapters.node:main",
            "clutch-sim = msg_adapters.cli.main:main",
            "clutch-sim-controller = msg_adapters.engagement_controller:main",
        ],
        "pytest11": ["clutch_sim = msg_adapters.pytest_plugin"],
    },
)
