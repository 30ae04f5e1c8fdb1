"""The `calibrate RUN [RUN...]` command: find where simulation and measurement disagree,
name the missing effect, add it to the model, and show the gap shrink (docs/calibration.md).

For each measured run (a bag or a CSV folder with its scenario file, docs/measured-runs.md):

1. simulate the same set-up with the current model (the scenario's sole; the measured valve
   commands replace the scenario's valve events and trigger), sample it through the run's own
   sensors (rate, filter, declared delay), align it (a time offset by cross-correlation, then
   refined by least squares; a constant bias per channel), and compute the residual per
   channel and per phase of the test against the noise floor of each channel;
2. check the input (missing channel, wrong units, clipped sensor, a scenario that does not
   match the data) and stop with a diagnosis rather than fit nonsense;
3. fit every applicable catalogue effect (``effects.CATALOGUE``: robust least squares,
   several starts), rank them by BIC and by the error on held-out blocks of the run, warn
   where two cannot be told apart, name the best if it brings the residual to the noise
   floor ("explained"), else try a second effect on top of the first (greedy), else say
   "unexplained"; "no_discrepancy" when the model already matches within noise;
4. write the calibrated model (calibrated_sole.yaml, a ROS params file the core and the plant
   node load; calibrated_scenario.yaml; calibrated_sensors.yaml for a sensor delay);
5. report before/after residuals per channel and phase, on the fitted run and on a held-out
   run if one is given (--holdout), as report.json, report.md and overlay.png.

Exit status: 0 (any verdict), 2 bad input (diagnosis printed and written to report.json).

This module is the command line only: the workflow is ``workflow.calibrate`` (its steps in
the modules it names), the report ``report.Report``, the files it writes ``outputs``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from slipsole_sim.params import ParameterError

from .effects import CATALOGUE
from .measured import read_run
from .options import Options
from .outputs import print_table, write_outputs
from .workflow import calibrate


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="calibrate",
        description="Find where simulation and measurement disagree, name "
        "the missing effect from the catalogue, add it to the model and show the gap shrink "
        "(docs/calibration.md; formats: docs/measured-runs.md).",
    )
    ap.add_argument("runs", nargs="+", help="measured runs: bag folder/.mcap/.db3 or CSV folder")
    ap.add_argument(
        "--scenario", default=None, help="scenario file (default: scenario.yaml in/beside each run)"
    )
    ap.add_argument("--holdout", nargs="*", default=[], help="held-out runs of the same rig")
    ap.add_argument("--out", default="out/calibrate", help="output folder")
    ap.add_argument("--effects", default=None, help="comma-separated subset of the catalogue")
    ap.add_argument("--max-effects", type=int, default=2)
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    opts = Options(max_effects=a.max_effects, workers=a.workers, progress=not a.quiet)
    if a.effects:
        names = tuple(s.strip() for s in a.effects.split(",") if s.strip())
        for n in names:
            if n not in CATALOGUE:
                print(
                    f"calibrate: unknown effect {n!r}; known: {', '.join(CATALOGUE)}",
                    file=sys.stderr,
                )
                return 2
        opts.effects = names
    try:
        runs = [read_run(p, a.scenario) for p in a.runs]
        hold = [read_run(p, a.scenario) for p in a.holdout]
    except (ParameterError, OSError) as exc:
        print(f"calibrate: cannot read the run: {exc}", file=sys.stderr)
        return 2
    report = calibrate(runs, hold, opts)
    out = Path(a.out)
    write_outputs(report, runs, out)
    print_table(report)
    print(
        f"wrote {out}/report.json, report.md"
        + (", overlay.png, calibrated_sole.yaml" if not report.bad_input else ""),
        file=sys.stderr,
    )
    return 2 if report.bad_input else 0


if __name__ == "__main__":
    sys.exit(main())
