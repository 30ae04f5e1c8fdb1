import os

from setuptools import find_namespace_packages, setup

PACKAGE_NAME = "slipsole_calibration"

setup(
    name=PACKAGE_NAME,
    version="0.1.0",
    packages=find_namespace_packages(
        include=[PACKAGE_NAME, PACKAGE_NAME + ".*"], exclude=["*.__pycache__"]
    ),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE_NAME]),
        (os.path.join("share", PACKAGE_NAME), ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="SlipSole team",
    maintainer_email="team@slipsole.dev",
    description="SlipSole calibration workflow (ROS-free): measured runs, the effect catalogue, "
    "the run generator, fits and verdicts.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "calibrate = slipsole_calibration.calibrate:main",
        ],
    },
)
