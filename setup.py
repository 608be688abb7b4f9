"""ament_python package setup (also a plain pip-installable package)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "tethered_net_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*", "controllers", "controllers.*"]),
    package_data={PACKAGE: ["scenarios/*.yaml", "targets/*.urdf", "config/*.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/scenarios", glob(f"{PACKAGE}/scenarios/*.yaml")),
        (f"share/{PACKAGE}/targets", glob(f"{PACKAGE}/targets/*.urdf")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/foxglove", glob("foxglove/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="tethered-net-sim developers",
    maintainer_email="dev@tethered-net-sim.invalid",
    description="Tethered-net debris capture simulator (PyBullet + XPBD, ROS 2 Jazzy).",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "tnet = tethered_net_sim.cli:main",
            "physics_node = tethered_net_sim.physics_node:main",
            "open_loop_controller = controllers.nodes.open_loop_node:main",
            "pd_tension_controller = controllers.nodes.pd_tension_node:main",
            "gain_scheduled_controller = controllers.nodes.gain_scheduled_node:main",
            "station_keeping_controller = controllers.nodes.station_keeping_node:main",
            "recorder_node = tethered_net_sim.recorder_node:main",
            "player_node = tethered_net_sim.player_node:main",
        ],
    },
)
