from setuptools import find_packages, setup

package_name = "i24_deploy"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="i24 team",
    maintainer_email="i24@example.org",
    description="The graph across hosts: deployment files, i24-deploy, and a generator from "
                "the instrument's host assignment.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "i24-deploy = i24_deploy.cli:main",
        ],
    },
)
