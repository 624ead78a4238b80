"""ament_python package definition for flutter_ros (colcon build, or pip install into a venv)."""

import os
from glob import glob

from setuptools import Distribution, find_packages, setup
from setuptools.command.develop import develop
from setuptools.command.install import install

package_name = "flutter_ros"

#: Where ``ros2 run`` looks for a package's executables, relative to the install prefix.
EXECUTABLE_DIR = f"lib/{package_name}"


def _keep_console_scripts(distribution, scripts_dir, data_dir):
    """Drop the ``ros_wrappers/`` data files where the console scripts themselves go to lib/flutter_ros.

    The wrappers stand in for the console scripts that pip puts in ``bin/`` only. colcon runs
    ``setup.py install`` (or ``develop``) with setup.cfg's script dirs, so console scripts and data
    files both land in lib/flutter_ros there, and a wrapper must not replace the real script. (Today's
    setuptools happens to run install_scripts after install_data, so the script would win anyway; this
    does not depend on that order, and the install record lists each file once.)
    """
    if os.path.realpath(scripts_dir) == os.path.realpath(os.path.join(data_dir, EXECUTABLE_DIR)):
        distribution.data_files[:] = [entry for entry in distribution.data_files if entry[0] != EXECUTABLE_DIR]


class InstallKeepingConsoleScripts(install):
    """``setup.py install`` (colcon build) whose console scripts are not overwritten by the wrappers."""

    def run(self):
        _keep_console_scripts(self.distribution, self.install_scripts, self.install_data)
        super().run()


class DevelopKeepingConsoleScripts(develop):
    """``setup.py develop`` (colcon build --symlink-install), the same for colcon's ``symlink_data``."""

    def run(self):
        _keep_console_scripts(self.distribution, self.script_dir, self.get_finalized_command("install").install_data)
        super().run()


class DistributionWithEditableData(Distribution):
    """setuptools' editable_wheel installs data files only if the distribution ``has_data()``, a method
    that does not exist (``has_data_files()`` does; pypa/setuptools#3399), so ``pip install -e .``
    would leave out the ament marker, package.xml, msg_config and the wrappers."""

    def has_data(self):
        return self.has_data_files()


setup(
    name=package_name,
    distclass=DistributionWithEditableData,
    version="0.1.0",
    packages=find_packages(include=[package_name, f"{package_name}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/msg_config", glob("msg_config/*.yaml")),
        (f"share/{package_name}/launch", sorted(glob("launch/*.launch.py"))),
        (f"share/{package_name}/urdf", sorted(glob("urdf/*.xacro"))),
        (f"share/{package_name}/config", sorted(glob("config/*.yaml"))),
        (f"share/{package_name}/layouts", sorted(glob("layouts/*.json") + glob("layouts/*.xml"))),
        (EXECUTABLE_DIR, sorted(glob("ros_wrappers/*"))),
    ],
    cmdclass={"install": InstallKeepingConsoleScripts, "develop": DevelopKeepingConsoleScripts},
    # bounded to the versions the suite runs with (requirements-test.txt narrows them for CI)
    install_requires=[
        "setuptools",
        "numpy>=2.4,<3",
        "scipy>=1.17,<2",
        "pyyaml>=6.0,<7",
        "mcap>=1.6,<2",
        "mcap-ros2-support>=0.6,<0.7",
        "zstandard>=0.26,<1",
        # mcap's lz4 chunk compression (record.compression = lz4, and bags written with it)
        "lz4>=4.4,<5",
        # the compiled batch kernels (integrate/compiled_kernels.py); tested with 0.68.1
        "numba>=0.68,<0.69",
        # the Foxglove WebSocket server of the sim and the replay (foxglove.enabled; flutter_ros/ros/foxglove);
        # tested with 0.30.3: the API (ServerListener, PlaybackControl) moves between minor releases
        "foxglove-sdk>=0.30.3,<0.31",
        # expands urdf/flutter_fin.urdf.xacro for /robot_description (display.robot_description); tested with 2.2.0
        "xacro>=2.1,<3",
    ],
    # imported only by the figure and report commands (plot) and by sweeps with a progress bar or on
    # Dask (sweep); flutter_ros.extras.require names the extra when one is missing
    extras_require={
        "plot": ["matplotlib>=3.11,<4"],
        "sweep": ["tqdm>=4.70,<5", "dask[distributed]>=2026.11,<2027"],
    },
    zip_safe=False,
    maintainer="flutter_ros developers",
    maintainer_email="flutter-ros@example.org",
    description="Nonlinear aeroelastic missile-fin simulator (slender wing/body, hinge freeplay) for ROS 2 Jazzy",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "flutter-ros = flutter_ros.cli:main",
            "sim = flutter_ros.ros.entry:sim",
            "replay = flutter_ros.ros.entry:replay",
            "response_monitor = flutter_ros.ros.entry:response_monitor",
            "pd_hold = flutter_ros.ros.entry:pd_hold",
            "lco_suppressor = flutter_ros.ros.entry:lco_suppressor",
            "freeplay_preload = flutter_ros.ros.entry:freeplay_preload",
        ],
        "pytest11": ["flutter_ros = flutter_ros.testing.plugin"],
    },
)
