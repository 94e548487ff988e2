from glob import glob

from setuptools import find_packages, setup

package_name = "i24_detect"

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
    package_data={package_name: ["models/*.pt"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="i24 team",
    maintainer_email="i24@example.org",
    description="3D-box detector (torch RetinaNet, two-frame input), training, replay, detector node.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "i24-detector = i24_detect.nodes.detector_node:main",
            "i24-train = i24_detect.train:main",
            "i24-eval-detector = i24_detect.evaluate:main",
            "i24-detect = i24_detect.detect_bag:main",
        ],
    },
)
