"""choirbot: one pip-installable project holding the library, the examples and the simulator.

``pip install .`` also builds the rosidl interface packages in ``choirbot_interfaces/``,
``vendor/tf2_msgs/`` and ``vendor/crazyflie_interfaces/`` (CMake, through
scikit-build-core) and installs them into the same environment prefix. The vendored ones
are upstream's tf2_msgs (``/tf``) and Crazyswarm2's crazyflie_interfaces, which the ROS 2
Jazzy wheels do not include.
"""

from pathlib import Path

from setuptools import find_packages, setup

HERE = Path(__file__).resolve().parent
INTERFACES = (HERE / "choirbot_interfaces").as_uri()
TF2_MSGS = (HERE / "vendor" / "tf2_msgs").as_uri()
CRAZYFLIE_INTERFACES = (HERE / "vendor" / "crazyflie_interfaces").as_uri()

setup(
    name="choirbot",
    version="0.1.0",
    description="Distributed control of robot teams over ROS 2 Jazzy, with a pybullet TurtleBot3 world",
    long_description=(HERE / "README.md").read_text(encoding="utf-8"),
    long_description_content_type="text/markdown",
    license="GPL-3.0-only",
    python_requires=">=3.10",
    packages=find_packages(
        include=["choirbot", "choirbot.*", "choirbot_examples", "choirbot_examples.*", "sim_bridge"]
    ),
    package_data={
        "choirbot.ros": ["fastdds.xml"],
        "sim_bridge": ["urdf/*.urdf"],
        "choirbot_examples": ["scenarios/*.yaml", "sweeps/*.yaml"],
    },
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/choirbot"]),
        ("share/choirbot", ["package.xml"]),
    ],
    install_requires=[
        f"ros-choirbot-interfaces @ {INTERFACES}",
        f"ros-vendor-tf2-msgs @ {TF2_MSGS}",
        f"ros-vendor-crazyflie-interfaces @ {CRAZYFLIE_INTERFACES}",
        "ros-jazzy-rclpy[fastrtps]",
        "ros-jazzy-common-interfaces",
        "numpy",
        "pybullet",
        "matplotlib",
        "pyyaml",
        "mcap",
        "imageio-ffmpeg",  # the ffmpeg that encodes every run's video (choirbot.viz.video)
        "foxglove-sdk",  # --foxglove: the live Foxglove server (choirbot.viz.foxglove_server)
        "scipy",  # the optimisation layer's centralised references (linear_sum_assignment)
        "clarabel",  # the MPC's QPs (choirbot.core.mpc)
        "dask[distributed]",  # sweeps: their runs on a Dask cluster (choirbot.sweep)
        "pyarrow",  # a sweep's table in Parquet (choirbot.sweep.table)
    ],
    # mcap-ros2-support: an MCAP reader that is not this project's, to check its bags;
    # setuptools: colcon's way of installing this package, run by tests/test_colcon.py;
    # python-xlib: closes pybullet's window as a window manager would (tests/test_gui.py);
    # websockets and protobuf: a Foxglove client, as the app is one (tests/foxglove_client.py)
    extras_require={
        "test": [
            "pytest",
            "pytest-xdist",  # the suite's tests side by side (pytest.ini: -n 4)
            "ruff",
            "mcap-ros2-support",
            "quadprog",
            "osqp",  # scripts/bench_mpc.py: the QP solver the MPC does not use, measured
            "setuptools",
            "python-xlib",
            "websockets",
            "protobuf",
        ]
    },
    entry_points={
        "console_scripts": [
            "choirbot_formationcontrol_guidance = choirbot_examples.formationcontrol.guidance:main",
            "choirbot_formationcontrol_controller = choirbot_examples.formationcontrol.controller:main",
            "choirbot_agent = choirbot.runner.agents:main",
            "choirbot_formationcontrol_agent = choirbot.runner.agents:main",
            "choirbot_turtlebot_spawner = choirbot_examples.turtlebot_spawner:main",
            "choirbot_simulator = sim_bridge.simulator:main",
            "choirbot = choirbot.cli:main",
        ],
    },
)
