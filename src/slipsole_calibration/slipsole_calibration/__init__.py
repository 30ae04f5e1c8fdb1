"""SlipSole calibration (ROS-free): measured runs, the effect catalogue, the run generator, fits
and verdicts (docs/calibration.md).

One concern per module, in the order the workflow uses them (each imports only those above):

- ``measured``: measured runs (bag or CSV) read and written, in SI and scenario time;
- ``effects``: the catalogue of candidate effects; ``runs_generator``: runs with one hidden;
- ``options``: the settings (``Options``) and the progress log;
- ``report``: the report as plain data (``Report`` and its parts, to_dict / from_dict);
- ``noise``: a channel's noise floor from its own samples;
- ``phases``: the phases of a test, labelled from the simulated truth;
- ``run_model``: one run's set-up simulated, sampled, aligned, residuals against the floor;
- ``diagnosis``: bad-input checks (missing channel, units, clipping, wrong rig);
- ``problem``: the fitting problem (``Spec``, ``Problem``: residual vector, statistics, BIC);
- ``fit``: one model fitted from several starts (``fit_spec``), many in a pool (``FitPool``);
- ``criteria``: when there is a discrepancy, when a candidate is significant or explains;
- ``candidates``: which effects to try, fitted and ranked, the best polished;
- ``workflow``: ``calibrate(runs, holdout, opts) -> Report``, step by step;
- ``outputs``: report.json, report.md, overlay.png and the calibrated parameter files;
- ``calibrate``: the ``calibrate`` command line.
"""
