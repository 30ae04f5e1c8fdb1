import os

from setuptools import find_namespace_packages, setup

PACKAGE_NAME = "slipsole_tools"

setup(
    name=PACKAGE_NAME,
    version="0.1.0",
    packages=find_namespace_packages(
        include=[PACKAGE_NAME, PACKAGE_NAME + ".*"], exclude=["*.__pycache__"]
    ),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE_NAME]),
        (os.path.join("share", PACKAGE_NAME), ["package.xml"]),
        (os.path.join("share", PACKAGE_NAME, "foxglove"), ["foxglove/slipsole_live.json"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="SlipSole team",
    maintainer_email="team@slipsole.dev",
    description="SlipSole tools on top of every package: the demo, benchmarks, the thesis "
    "reproduction, offline and batch evaluation.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "demo = slipsole_tools.demo:main",
            "reproduce = slipsole_tools.reproduce:main",
            "evaluate = slipsole_tools.evaluate:main",
            "bench = slipsole_tools.bench:main",
            "detector_eval = slipsole_tools.detector_eval:main",
            "import_imu = slipsole_tools.imu_import:main",
            "real_gait_eval = slipsole_tools.real_gait_eval:main",
            "foxglove_bridge = slipsole_tools.nodes.foxglove_bridge:main",
            "campaign = slipsole_tools.campaign:main",
        ],
    },
)
