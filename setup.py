"""ament_python package definition for flutter_ros (colcon build, or pip install into a venv)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "flutter_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=[package_name, f"{package_name}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/msg_config", glob("msg_config/*.yaml")),
    ],
    install_requires=["setuptools", "numpy", "scipy", "pyyaml", "mcap", "zstandard"],
    zip_safe=False,
    maintainer="flutter_ros developers",
    maintainer_email="flutter-ros@example.org",
    description="Nonlinear aeroelastic missile-fin simulator (slender wing/body, hinge freeplay) for ROS 2 Jazzy",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "flutter-ros = flutter_ros.cli:main",
            "sim = flutter_ros.ros.sim_node:main",
            "replay = flutter_ros.ros.replay_node:main",
            "pd_hold = flutter_ros.controllers.pd_hold:main",
            "lco_suppressor = flutter_ros.controllers.lco_suppressor:main",
        ],
        "pytest11": ["flutter_ros = flutter_ros.testing.plugin"],
    },
)
