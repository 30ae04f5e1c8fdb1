"""docs/parameters.md, generated from the parameter dataclasses (``slipsole_common.schema``).

``python -m slipsole_tools.parameters_doc --write`` rewrites docs/parameters.md; ``--check``
exits 1 when the committed file differs from what the dataclasses give (a test runs the same
comparison). ``NODES`` is the one list of which dataclasses each node declares.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from slipsole_common import schema
from slipsole_detector.detector import DetectorConfig, DetectorNodeConfig
from slipsole_detector.impulse import ImpulseConfig, ImpulseNodeConfig
from slipsole_sim.gait import GaitParams
from slipsole_sim.imu_errors import ImuErrorModel
from slipsole_sim.node_config import SolePlantConfig
from slipsole_sim.params import SoleParams
from slipsole_sim.sensors import SENSOR_NAMES, SensorSpec, SensorSuite
from slipsole_valves.controller import ControllerConfig, ControllerNodeConfig

from .live_view import LiveViewConfig

DOC = Path(__file__).resolve().parents[3] / "docs" / "parameters.md"

#: node name -> (package, [(dataclass instance, parameter prefix)]) as each node declares them
NODES = {
    "sole_plant": ("slipsole_sim", [(SolePlantConfig(), ""), (SoleParams(), "sole")]),
    "slip_detector": ("slipsole_detector", [(DetectorConfig(), ""), (DetectorNodeConfig(), "")]),
    "valve_controller": (
        "slipsole_valves",
        [(ControllerConfig(), ""), (ControllerNodeConfig(), "")],
    ),
    "impulse_monitor": ("slipsole_detector", [(ImpulseConfig(), ""), (ImpulseNodeConfig(), "")]),
    "foxglove_bridge": ("slipsole_tools", [(LiveViewConfig(), "")]),
}


def node_parameters(node: str) -> set:
    """Every parameter name the node declares."""
    return {e.name for obj, prefix in NODES[node][1] for e in schema.entries(obj, prefix)}


def check_params_file(doc, path: str = "params file") -> None:
    """Refuse a ROS 2 params file (parsed YAML) with a key no node it addresses declares:
    a node's own section must only hold that node's parameters; a ``/**`` section only
    parameters that some node declares."""
    every = set().union(*(node_parameters(n) for n in NODES))
    wild_seen = False
    for node in NODES:
        own, wild = schema.params_file_section(doc, node)
        schema.check_keys(own, node_parameters(node), f"{path}: {node}")
        if wild and not wild_seen:
            schema.check_keys(wild, every, f"{path}: /**")
            wild_seen = True


INTRO = """\
# Parameters

GENERATED from the parameter dataclasses by `python -m slipsole_tools.parameters_doc --write`
(a test checks that this file equals what they give): do not edit by hand. Each field is
declared once, with `slipsole_common.schema.param` (unit, range, description); the same
declaration validates the values (errors name the dotted field), gives each node its ROS
parameter descriptors (description, `floating_point_range` / `integer_range`, the allowed
values in `additional_constraints`) and writes these tables.

All values are SI (REP 103). Ranges: `[a, b]` closed, `(a, b]` open at a, `>= a`, `one of: ...`.
ROS parameters are typed: a float needs a decimal point (`-p body_mass:=70.0`, not `70`).
Every node parameter is read-only and read at start; pass them with
`--ros-args --params-file FILE` (a ROS 2 params file: `<node>:` or `/**:` then
`ros__parameters:`, nested mappings = dotted names) or `-p name:=value`.
`evaluate BAG --params-file FILE` reads the same file (the `slip_detector`, `valve_controller`
and `impulse_monitor` sections and `/**`), so the offline evaluation runs with the live
graph's parameters.
"""


def _sensor_defaults() -> str:
    suite = SensorSuite()
    names = [e.name for e in schema.entries(SensorSpec())]
    lines = ["| sensor | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for s in SENSOR_NAMES:
        spec = getattr(suite, s)
        lines.append(
            f"| `{s}` | " + " | ".join(schema.cell(getattr(spec, n)) for n in names) + " |"
        )
    return "\n".join(lines)


def render() -> str:
    out = [INTRO]
    out.append("## Nodes\n")
    for node, (pkg, configs) in NODES.items():
        classes = ", ".join(f"`{type(obj).__name__}`" for obj, _ in configs)
        out.append(f"### {node} ({pkg})\n")
        out.append(f"Declared from {classes}.\n")
        rows = [e for obj, prefix in configs if not prefix for e in schema.entries(obj)]
        out.append(schema.markdown_rows(rows, "####"))
        if any(prefix for _, prefix in configs):
            out.append(
                "Plus every field of the sole (`SoleParams`, below) as "
                "`sole.<section>.<field>`, e.g. `sole.masses.m1`; its defaults are "
                "config/sole.yaml, which equals the dataclass defaults.\n"
            )
    out.append("## Sole (`SoleParams`, slipsole_sim/params.py)\n")
    out.append(
        "The plant's parameters: the `sole.*` parameters of sole_plant, the `sole:` "
        "section of a scenario (docs/scenarios.md) and config/sole.yaml.\n"
    )
    out.append(schema.markdown(SoleParams(), "sole"))
    out.append("## Gait (`GaitParams`, slipsole_sim/gait.py)\n")
    out.append(
        "The `gait:` section of a gait scenario (docs/gait.md). A `[low, high]` pair is "
        "drawn uniformly per step; a number is a fixed value.\n"
    )
    out.append(schema.markdown(GaitParams(), "gait"))
    out.append("## Sensors (`SensorSpec`, slipsole_sim/sensors.py)\n")
    out.append(
        "The `sensors:` section of a scenario: `sensors.<sensor>.<field>`, one "
        '`SensorSpec` per sensor. "sensor unit" is the unit of the sensor\'s stream '
        "(m/s^2, rad/s, m/m, N, N m, Pa, rad).\n"
    )
    out.append(schema.markdown(SensorSpec(), "sensors.<sensor>"))
    out.append(
        "Defaults of the suite (`SensorSuite`; where each number comes from: "
        "slipsole_sim/sensors.py):\n"
    )
    out.append(_sensor_defaults())
    out.append("## IMU errors (`ImuErrorModel`, slipsole_sim/imu_errors.py)\n")
    out.append(
        "The sole IMU's errors, one recording's values drawn uniformly from each range "
        "(per step in `detector_eval`, where they are on by default; sources in the module "
        "doc and docs/gait.md).\n"
    )
    out.append(schema.markdown(ImuErrorModel(), "imu_errors"))
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="parameters_doc", description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--write", action="store_true", help=f"rewrite {DOC}")
    g.add_argument("--check", action="store_true", help="exit 1 if the file is out of date")
    a = ap.parse_args(argv)
    text = render()
    if a.write:
        DOC.write_text(text)
        print(f"wrote {DOC}", file=sys.stderr)
    elif a.check:
        if not DOC.exists() or DOC.read_text() != text:
            print(
                f"{DOC} is out of date: run python -m slipsole_tools.parameters_doc --write",
                file=sys.stderr,
            )
            return 1
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
