from glob import glob

from setuptools import find_packages, setup

package_name = "i24_web"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["static/*", "foxglove/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/schema", glob("schema/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="i24 team",
    maintainer_email="i24@example.org",
    description="A browser view of the running graph (i24-web).",
    license="MIT",
    entry_points={
        "console_scripts": [
            "i24-web = i24_web.nodes.web_node:main",
            "i24-foxglove = i24_web.nodes.foxglove_node:main",
            "i24-label = i24_web.label_cli:main",
        ],
    },
)
