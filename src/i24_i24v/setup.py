from glob import glob

from setuptools import find_packages, setup

package_name = "i24_i24v"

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
    description="The I-24 Video (I24V) release: import, export, video source, release layout from a simulated scenario.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "i24-i24v = i24_i24v.cli:main",
            "i24-video-source = i24_i24v.nodes.video_source:main",
        ],
    },
)
