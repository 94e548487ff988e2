from glob import glob

from setuptools import find_packages, setup

package_name = "i24_track"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/trackers", glob("config/trackers/*.yaml")),
        ("share/" + package_name + "/schema", glob("schema/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="i24 team",
    maintainer_email="i24@example.org",
    description="Roadway projection, trackers (SORT, IOUT, KIOU, ByteTrack, Oracle), tracker node, evaluation.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "i24-roadway-projector = i24_track.nodes.roadway_projector:main",
            "i24-tracker = i24_track.nodes.tracker_node:main",
            "i24-track-merger = i24_track.nodes.merger_node:main",
            "i24-track = i24_track.cli:main_track",
            "i24-eval = i24_track.cli:main_eval",
            "i24-bench-trackers = i24_track.cli:main_bench",
            "i24-link = i24_track.linking.cli:main_link",
        ],
    },
)
