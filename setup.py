"""ament_python package bushing_ros; the same file serves a plain pip install."""
from glob import glob

from setuptools import find_packages, setup

package_name = "bushing_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/programs", glob("config/programs/*.yaml")),
        ("share/" + package_name + "/config/examples", glob("config/examples/*.yaml")),
        ("share/" + package_name + "/config/rig", glob("config/rig/*.yaml")),
        ("share/" + package_name + "/tools", ["tools/check_log_contract.py"]),
    ],
    package_data={"bushing_ros.logs": ["msg/*/*.msg", "msg/*/*.hash"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="bushing_ros developers",
    maintainer_email="bushing_ros@example.com",
    description="Virtual nonlinear viscoelastic bushing and test rig for ROS 2",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "bushing_node = bushing_ros.nodes.bushing_node:main",
            "rig_emulator = bushing_ros.nodes.rig_emulator:main",
            "bushing = bushing_ros.cli:main",
        ],
    },
)
