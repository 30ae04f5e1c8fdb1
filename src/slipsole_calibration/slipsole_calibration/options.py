"""The calibration's settings (``Options``) and its progress log."""

from __future__ import annotations

from dataclasses import dataclass

from .effects import EFFECT_NAMES


@dataclass
class Options:
    effects: tuple = EFFECT_NAMES
    max_effects: int = 2
    n_starts: int = 2  # least-squares starts per candidate (from the best grid points)
    grid_points: int = 16  # grid points per candidate before the starts (1-D: evenly spaced)
    max_nfev: int = 30
    loss: str = "soft_l1"
    f_scale: float = 3.0  # residuals in noise units: quadratic within 3 sigma
    block: float = 0.05  # s, held-out blocks
    holdout_every: int = 5  # every 5th block is held out (20 %)
    max_time_offset: float = 0.05  # s, alignment window
    max_time_offset_known_zero: float = 0.01  # s, the same when measurement.time_zero is given
    timing_jitter: float = 1e-5  # s, sample-time uncertainty of the DAQ (floor += jitter |dy/dt|)
    disc_ratio: float = 1.15  # rms / noise of a channel above which there is a discrepancy
    phase_ratio: float = 1.6  # the same for one phase of one channel (>= min_phase samples)
    min_phase: int = 40
    explained_ratio: float = 1.10  # every channel within 10 % of its noise floor
    explained_phase_ratio: float = 1.6
    min_delta_bic: float = 10.0  # evidence an effect must bring
    min_improvement: float = 0.03  # ... and the rms/noise of some channel must drop by this
    confound_bic: float = 10.0  # two candidates closer than this cannot be told apart
    # refit the named effect with a quarter step where the fitting step's numerical error is
    # at least this many noise floors (rms) on some channel
    fine_polish: float = 0.25
    workers: int = 2
    progress: bool = True


def log(opts: Options, msg: str) -> None:
    """A progress line on stdout (``opts.progress``)."""
    if opts.progress:
        print(f"calibrate: {msg}", flush=True)
