from glob import glob

from setuptools import find_packages, setup

package_name = "i24_msgs_py"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="i24 team",
    maintainer_email="i24@example.org",
    description="numpy <-> i24_msgs conversion, topic names and QoS, rosbag2/MCAP I/O, recorder and player.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "i24-record = i24_msgs_py.entry:record",
            "i24-play = i24_msgs_py.entry:play",
            "i24-launch = i24_msgs_py.entry:launch",
            "i24-bag = i24_msgs_py.bag_cli:main",
        ],
    },
)
