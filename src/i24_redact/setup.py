from glob import glob

from setuptools import find_packages, setup

package_name = "i24_redact"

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
    description="Privacy (seed App. 7): virtual masks, time-ranged polygons and licence plates "
                "redacted before a frame is recorded or published.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "i24-redact = i24_redact.cli:main",
            "i24-redactor = i24_redact.nodes.redactor_node:main",
        ],
    },
)
