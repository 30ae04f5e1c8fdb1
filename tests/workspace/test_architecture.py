"""The package map's one-way doors (docs/architecture.md): who may import whom, declared in
package.xml, and which modules may import rclpy."""

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"

# package -> the workspace packages it may import (transitively allowed ones must be listed too)
ALLOWED = {
    "slipsole_msgs": set(),
    "slipsole_common": {"slipsole_msgs"},
    "slipsole_sim": {"slipsole_common", "slipsole_msgs"},
    "slipsole_detector": {"slipsole_common", "slipsole_msgs"},
    "slipsole_valves": {"slipsole_common", "slipsole_msgs"},
    "slipsole_bags": {"slipsole_common", "slipsole_msgs"},
    "slipsole_calibration": {"slipsole_sim", "slipsole_bags", "slipsole_common", "slipsole_msgs"},
    "slipsole_tools": {
        "slipsole_sim",
        "slipsole_detector",
        "slipsole_valves",
        "slipsole_bags",
        "slipsole_calibration",
        "slipsole_common",
        "slipsole_msgs",
    },
}
# the ROS layer: the only modules that may import rclpy (or ROS message modules) at all
ROS_MODULES = {
    "slipsole_common": {"rosnode.py"},
    "slipsole_tools": {"demo.py", "bench.py", "bags_bench.py", "latency_bench.py", "soak.py"},
}
ROS_PACKAGES = (
    "rclpy",
    "rosgraph_msgs",
    "sensor_msgs",
    "geometry_msgs",
    "diagnostic_msgs",
    "std_msgs",
    "std_srvs",
    "rcl_interfaces",
    "builtin_interfaces",
)


def _modules(pkg):
    root = SRC / pkg / pkg
    return sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)


def _imports(path):
    """Top-level package names imported anywhere in the file (function-level imports too)."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name.split(".")[0], node.lineno
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module.split(".")[0], node.lineno


def _declared(pkg):
    root = ET.parse(SRC / pkg / "package.xml").getroot()
    tags = ("depend", "exec_depend", "build_depend", "build_export_depend")
    return {e.text.strip() for t in tags for e in root.iter(t)}


PYTHON_PACKAGES = [p for p in ALLOWED if p != "slipsole_msgs"]


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_imports_point_one_way(pkg):
    bad = [
        f"{m.relative_to(SRC)}:{line} imports {name}"
        for m in _modules(pkg)
        for name, line in _imports(m)
        if name.startswith("slipsole_") and name != pkg and name not in ALLOWED[pkg]
    ]
    assert not bad, "imports against the package map:\n" + "\n".join(bad)


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_every_imported_workspace_package_is_declared(pkg):
    used = {
        name
        for m in _modules(pkg)
        for name, _ in _imports(m)
        if name.startswith("slipsole_") and name != pkg
    }
    missing = used - _declared(pkg)
    assert not missing, f"{pkg}/package.xml does not declare {sorted(missing)}"


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_cores_are_ros_free(pkg):
    allowed = ROS_MODULES.get(pkg, set())
    bad = []
    for m in _modules(pkg):
        rel = m.relative_to(SRC / pkg / pkg)
        if rel.parts[0] == "nodes" or str(rel) in allowed:
            continue
        bad += [
            f"{m.relative_to(SRC)}:{line} imports {name}"
            for name, line in _imports(m)
            if name in ROS_PACKAGES
        ]
    assert not bad, "ROS imports outside the node layer:\n" + "\n".join(bad)


def test_detector_and_valves_never_see_the_simulator():
    # the same rule as above, said once more where it matters most: what a real sole could not
    # publish (the plant's truth) never reaches the detector or the valve controller
    for pkg in ("slipsole_detector", "slipsole_valves"):
        names = {name for m in _modules(pkg) for name, _ in _imports(m)}
        assert not names & {"slipsole_sim", "slipsole_calibration", "slipsole_tools"}
