from glob import glob

from setuptools import find_packages, setup

package_name = "i24_calib"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/schema", glob("schema/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="i24 team",
    maintainer_email="i24@example.org",
    description="Image, state plane and roadway coordinates; homography fitting and re-estimation; homography service.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "i24-homography-server = i24_calib.nodes.homography_server:main",
            "i24-homography-estimator = i24_calib.nodes.homography_estimator:main",
            "i24-calib = i24_calib.cli:main",
        ],
    },
)
