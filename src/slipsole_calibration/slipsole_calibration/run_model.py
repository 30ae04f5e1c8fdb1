"""The run model: one measured run's set-up simulated, sampled through the run's own sensors,
aligned and compared with the data sample by sample.

``measured_setup`` turns a measured run into the set-up to simulate (the recorded valve
commands replace the scenario's events); ``RunModel`` holds the measured samples on the
simulation's sample grid, their noise floor, fit / held-out masks and bias masks, and
simulates (cached), predicts, aligns (time offset) and forms the residuals against the floor
(noise, the model's numerical error, its abrupt jumps and its slope times the timing
uncertainty). The nuisances per channel (today: one constant bias, ``RunModel.bias``) are
estimated here, the physical parameters by the fit (``problem``, ``fit``).
"""

from __future__ import annotations

import copy
import math
from collections import OrderedDict

import numpy as np

from slipsole_sim.plant import Plant, Result
from slipsole_sim.sensors import SENSOR_NAMES, last_sample_index, sample_all, sensor_suite_from_dict

from .effects import CATALOGUE
from .measured import Channel, MeasuredRun
from .noise import noise_estimate
from .phases import PHASES, phase_labels

# the held-out runs (and a refit where the fitting step's numerical error is sizeable) are
# simulated with 1/4 of the fitting step (``RunModel.refine``)
HOLDOUT_REFINE = 4
# simulations a RunModel keeps (``RunModel.simulate``)
SIM_CACHE = 4


def measured_setup(run: MeasuredRun):
    """(scenario, set-up to simulate) of a measured run: its recorded valve commands replace
    the scenario's valve events and trigger; truth rows at every step."""
    sc = run.scenario()
    setup = copy.deepcopy(sc.setup)
    if run.valve_commands:
        # the measured commands are the inputs: they replace the scenario's events and trigger
        setup.valve_events = [
            (max(0.0, t), m, o) for t, m, o in run.valve_commands if t <= setup.duration
        ]
        setup.trigger = None
    # fitting model: truth rows every step, so the sensors interpolate the finest truth
    setup.params.integrator.record_interval = setup.params.integrator.dt
    return sc, setup


class RunModel:
    """One measured run and the machinery to compare the model with it."""

    def __init__(self, run: MeasuredRun, opts, label: str = "run"):
        self.run = run
        self.opts = opts
        self.label = label
        self.scenario, self.setup = measured_setup(run)
        self.duration = self.setup.duration
        modelled = set(SENSOR_NAMES)
        self.channels = [c for c in run.channels.values() if c.sensor in modelled and len(c) > 0]
        self.sensors: list[str] = []
        for c in self.channels:
            if c.sensor not in self.sensors:
                self.sensors.append(c.sensor)
        self.lab_suite = sensor_suite_from_dict(
            copy.deepcopy(self.scenario.sensors), "scenario.sensors"
        )
        self.rate = {}
        for sensor in self.sensors:
            rates = [c.rate for c in self.channels if c.sensor == sensor]
            self.rate[sensor] = float(np.nanmedian(rates))
            spec = getattr(self.lab_suite, sensor)
            if abs(spec.rate - self.rate[sensor]) > 0.02 * spec.rate:
                run.notes.append(
                    f"{sensor}: recorded at {self.rate[sensor]:.1f} Hz, scenario says "
                    f"{spec.rate:g} Hz: using the recorded rate"
                )
        # alignment window: the clocks agree to ~ms when the run says when t = 0 was
        default_off = (
            opts.max_time_offset
            if run.measurement.get("time_zero") is None
            else opts.max_time_offset_known_zero
        )
        self.max_off = float(run.measurement.get("max_time_offset", default_off))
        self.jitter = float(run.measurement.get("timing_jitter", opts.timing_jitter))
        # measured samples inside the simulated span, their sim indices, fit/hold masks
        self.meas = {}
        self.idx = {}
        self.n0 = {}
        self.t = {}
        self.fit = {}
        self.hold = {}
        self.sigma = {}
        for c in self.channels:
            R = self.rate[c.sensor]
            n0 = int(math.ceil(self.max_off * R)) + 1
            self.n0[c.sensor] = n0
            n_sim = last_sample_index(self.duration, R) + 1  # as the sensor bank samples
            k = np.rint(c.stamps * R).astype(int) + n0
            ok = (c.stamps >= 0.0) & (k >= 2 * n0) & (k < n_sim)
            self.meas[c.name] = c.values[ok]
            self.idx[c.name] = k[ok]
            self.t[c.name] = c.stamps[ok]
            blk = np.floor(c.stamps[ok] / opts.block).astype(int)
            hold = (blk % opts.holdout_every) == (opts.holdout_every // 2)
            self.hold[c.name] = hold
            self.fit[c.name] = ~hold
        declared = run.measurement.get("noise_floor") or {}
        self.noise_rho = {}
        for c in self.channels:
            v = self.meas[c.name]
            s, self.noise_rho[c.name] = noise_estimate(v)
            if c.name in declared:
                s = float(declared[c.name])
            scale = max(float(np.max(np.abs(v))) if len(v) else 1.0, 1e-12)
            # the estimate includes quantization; a constant channel gets a tiny floor
            self.sigma[c.name] = max(s, 1e-9 * scale)
        self.names = [c.name for c in self.channels if len(self.meas[c.name]) > 0]
        # how many samples of this noise are worth one independent one, for a sum of squares
        # (1 + 2 sum rho_k^2): the spread of an RMS over the run, and of the floor's estimate
        self.spread = {n: 1.0 + 2.0 * float(np.sum(self.noise_rho[n][1:] ** 2)) for n in self.names}
        self.num_err = {n: np.zeros(len(self.meas[n])) for n in self.names}
        self.floor = {n: np.full(len(self.meas[n]), self.sigma[n]) for n in self.names}
        self.last_floor = dict(self.floor)
        self.last_meas_floor = dict(self.sigma)
        self.bias_mask: dict[str, np.ndarray] = {}
        self.fit_dt = self.setup.params.integrator.dt
        # the last few simulations by plant effects: a finite-difference Jacobian perturbs
        # the effect parameters one by one and then the time offsets, which need the
        # unperturbed simulation again
        self._cache: OrderedDict = OrderedDict()
        self._by_name: dict[str, Channel] | None = None
        self.refined = 1  # the fitting step divided by this (``refine``)
        self.labels = None

    # ------------------------------------------------------------ simulation
    def simulate(self, plant_effects: tuple):
        """Truth of the set-up with ((name, {param: value}), ...) plant effects on (cached:
        the last ``SIM_CACHE`` distinct ones; the simulation is deterministic)."""
        key = tuple((n, tuple(sorted(v.items()))) for n, v in plant_effects)
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        setup = copy.deepcopy(self.setup)
        for name, vals in plant_effects:
            CATALOGUE[name].apply(setup.params, vals)
        result = Plant(setup).run()
        # None: the candidate's parameters make the model blow up
        truth: Result | None = result if np.all(np.isfinite(result.data)) else None
        self._cache[key] = (truth, setup)
        while len(self._cache) > SIM_CACHE:
            self._cache.popitem(last=False)
        return self._cache[key]

    def predict(self, truth, setup, offset: float, delays: dict) -> dict:
        """Model samples at the measured samples: {channel: array} (sensor units).

        A model that blew up (truth None) predicts a value far off every sample."""
        if truth is None:
            return {n: self.meas[n] + 1e3 * self.sigma[n] for n in self.names}
        suite = copy.deepcopy(self.lab_suite)
        for name in SENSOR_NAMES:
            spec = getattr(suite, name)
            spec.enabled = name in self.sensors
            if not spec.enabled:
                continue
            spec.noise_std, spec.bias, spec.quantization = 0.0, 0.0, 0.0
            spec.rate = self.rate[name]
            d = spec.delay + self.n0[name] / spec.rate + offset + delays.get(name, 0.0)
            spec.delay = min(max(d, 0.0), 10.0)
        streams = sample_all(truth, suite, setup.params, seed=0, pitch=setup.meta.get("pitch"))
        out = {}
        for c in self.channels:
            if c.name not in self.names:
                continue
            st = streams[c.sensor]
            y = st.column(c.field)
            k = np.clip(self.idx[c.name], 0, len(y) - 1)
            out[c.name] = y[k]
        return out

    def residuals(self, pred: dict, tolerant: bool = False) -> dict:
        """{channel: ((r - bias) / floor, bias)} over all kept samples, bias from the fit part.

        The floor is the noise floor, the model's numerical error, and the size of any abrupt
        jump of the model between neighbouring samples (a stop or lock-in resolved only to
        an integrator step: which sample it falls on is not a physical prediction, and
        without this the cost would jump with the parameters; with ``tolerant``, for the RMS
        reported and judged, the two samples of such a jump are also compared with the model
        on its other side, the nearer counting, so that one event a sample off does not
        dominate an RMS; the fit keeps the plain residual), and the model's slope times
        its timing uncertainty: the sample-time jitter (``measurement.timing_jitter``, default
        ``Options.timing_jitter``) and the model's event resolution, one integrator step
        (dt / sqrt(12)): events are decided at step boundaries, a real one happens anywhere."""
        out = {}
        # timing: the DAQ's jitter and the model's own event resolution (one step, uniform)
        tau = math.hypot(self.jitter, self.setup.params.integrator.dt / math.sqrt(12.0))
        for n in self.names:
            y = pred[n]
            r = self.meas[n] - y
            b = self.bias(n, r)
            ab = abrupt(y, self.sigma[n])
            jumps = np.flatnonzero(ab > 0)
            if tolerant and len(jumps):
                # next to an isolated jump the sample may show either side of it (the event
                # fell a fraction of a sample earlier or later): the nearer side is compared
                y_nb = y[np.clip(np.stack([jumps, jumps - 1, jumps + 1]), 0, len(y) - 1)]
                cand = self.meas[n][jumps] - y_nb
                r = r.copy()
                r[jumps] = cand[np.argmin(np.abs(cand - b), axis=0), np.arange(len(jumps))]
            slope = (
                np.gradient(y) * self.rate[self.channels_by_name[n].sensor]
                if len(y) > 2
                else np.zeros(len(y))
            )
            fl = np.sqrt(self.floor[n] ** 2 + ab**2 + (tau * slope) ** 2)
            self.last_floor[n] = fl
            # what a perfect model would leave: the sensor noise and the DAQ's sample-time
            # jitter on the slope (no allowance for the model's own numerics)
            self.last_meas_floor[n] = float(
                np.sqrt(self.sigma[n] ** 2 + np.mean((self.jitter * slope) ** 2))
            )
            out[n] = ((r - b) / fl, b)
        return out

    def bias(self, name: str, r: np.ndarray) -> float:
        """The constant bias of channel ``name`` in its residual ``r``: the mean over its
        samples at rest (``phase_of_samples``), else over its fitted part."""
        f = self.bias_mask.get(name, self.fit[name])
        return float(np.mean(r[f])) if f.any() else float(np.mean(r))

    def numerical_floor(self, opts) -> dict:
        """The model's own numerical error at the measured samples, added to the noise floor.

        The baseline is simulated again with a quarter of the step: where the two differ
        (events resolved only to a step: contact onsets, re-contacts, stick/slip), the model
        cannot be trusted to better than that difference, smoothed over +-3 samples. If the
        error is large (rms above the noise on some channel), the fitting step is halved
        (at most twice) and the error estimated again. Returns {channel: rms error}.
        """
        out = {}
        for attempt in range(3):
            p = self.setup.params.integrator
            truth, setup = self.simulate(())
            base = self.predict(truth, setup, 0.0, {})
            fine = copy.deepcopy(self.setup)
            fine.params.integrator.dt = p.dt / 4.0
            fine.params.integrator.record_interval = p.dt / 4.0
            tf = Plant(fine).run()
            pf = self.predict(tf, fine, 0.0, {})
            worst = 0.0
            for n in self.names:
                e = np.abs(base[n] - pf[n])
                if len(e) > 6:
                    e = np.max(
                        np.lib.stride_tricks.sliding_window_view(np.pad(e, 3, mode="edge"), 7),
                        axis=1,
                    )
                self.num_err[n] = e
                out[n] = rms(e)
                worst = max(worst, out[n] / self.sigma[n])
            if worst <= 1.0 or attempt == 2:
                break
            # refine the fitting step once
            p.dt = p.dt / 2.0
            p.record_interval = p.dt
            self._cache.clear()
        self.use_numerical_error()
        self.fit_dt = self.setup.params.integrator.dt
        return out

    def use_numerical_error(self, share: float = 1.0):
        """The floor: the noise and ``share`` of the model's numerical error (per sample)."""
        for n in self.names:
            self.floor[n] = np.sqrt(self.sigma[n] ** 2 + (share * self.num_err[n]) ** 2)

    def coarse_offset(self, truth, setup, delays: dict | None = None) -> float:
        """Time offset by cross-correlation: integer-sample shifts of the sim, best fit.

        Each shift d (a sample of the fastest channel) costs the sum over channels of the
        squared residual (bias removed) over the floor; the first least costly shift wins."""
        pred0 = self.predict(truth, setup, 0.0, delays or {})
        rmax = max(self.rate.values())
        shifts = range(-int(self.max_off * rmax), int(self.max_off * rmax) + 1)
        cost = np.zeros(len(shifts))
        for n in self.names:
            rate = self.rate[self.channels_by_name[n].sensor]
            # shifting the model by d: sample k - ms of the offset-0 prediction
            ms = [int(round((m / rmax) * rate)) for m in shifts]
            uniq = sorted(set(ms))
            rows = np.vstack([self._shifted(pred0[n], n, k) for k in uniq])
            r = self.meas[n] - rows
            r = r - np.mean(r, axis=1, keepdims=True)
            per = np.sum((r / self.floor[n]) ** 2, axis=1)  # row-wise: as one row at a time
            cost += per[np.searchsorted(uniq, ms)]
        best = (math.inf, 0.0)
        for m, c in zip(shifts, cost):
            if c < best[0]:
                best = (float(c), m / rmax)
        return best[1]

    def spec_noise(self, name: str) -> float:
        """The scenario's (datasheet) noise std of a channel, 0 if it declares none."""
        c = self.channels_by_name[name]
        spec = getattr(self.lab_suite, c.sensor)
        v = np.atleast_1d(np.asarray(spec.noise_std, dtype=float))
        if v.size == 1:
            return float(v[0])
        try:
            from slipsole_sim.sensors import SensorBank

            fields = SensorBank(self.lab_suite, self.setup.params).fields(c.sensor)
            return float(v[fields.index(c.field)])
        except (KeyError, ValueError, IndexError):
            return float(np.max(v))

    @property
    def channels_by_name(self):
        if self._by_name is None:
            self._by_name = {c.name: c for c in self.channels}
        return self._by_name

    def refine(self, factor: int) -> None:
        """Simulate this run's model with 1/factor of its step from now on (once)."""
        if self.refined >= factor:
            return
        p = self.setup.params.integrator
        p.dt = p.dt / factor
        p.record_interval = p.dt
        self._cache.clear()
        self.refined = factor

    def __getstate__(self):
        # what a fitting worker gets (``fit.FitPool``): the simulation cache is left behind
        state = dict(self.__dict__)
        state["_cache"] = OrderedDict()
        return state

    def _shifted(self, pred, name, ms):
        # pred is indexed like self.idx[name]; build the model at index idx - ms
        if ms == 0:
            return pred
        idx = self.idx[name]
        # values of the offset-0 model at sim indices idx - ms: interpolate over idx
        return np.interp(idx - ms, idx, pred)

    def phase_of_samples(self, truth, setup) -> dict:
        """Phase labels of the measured samples; also where each channel's bias is estimated:
        its samples at rest (static load, at least 30 of them, tared as a lab would), else
        its whole fitted part."""
        labels = phase_labels(truth, setup)
        tt = truth["t"]
        out = {}
        for n in self.names:
            i = np.clip(np.searchsorted(tt, self.t[n]), 0, len(tt) - 1)
            out[n] = labels[i]
            rest = self.fit[n] & (out[n] == PHASES.index("static_load"))
            if rest.sum() >= 30:
                self.bias_mask[n] = rest
        return out


def abrupt(y: np.ndarray, sig: float) -> np.ndarray:
    """Per sample: the size of an isolated jump of y next to it (else 0).

    A step between samples i and i+1 counts when it exceeds 20 noise floors and 8 times the
    largest of the two steps on either side (an impact's rise over several samples does not).
    """
    n = len(y)
    out = np.zeros(n)
    if n < 6:
        return out
    d = np.abs(np.diff(y))
    pad = np.pad(d, 2, mode="edge")
    neigh = np.maximum.reduce([pad[0:-4], pad[1:-3], pad[3:-1], pad[4:]])
    jump = (d > 20.0 * sig) & (d > 8.0 * neigh)
    if jump.any():
        idx = np.flatnonzero(jump)
        out[idx] = np.maximum(out[idx], d[idx])
        out[idx + 1] = np.maximum(out[idx + 1], d[idx])
    return out


_TRIM_VAR = 0.92478  # E[z^2 | z^2 below its 99 % point] for z ~ N(0, 1)


def rms_trim(z):
    """RMS without the largest 1 % of |z|, rescaled so that Gaussian noise reads 1."""
    n = len(z)
    if n < 100:
        return rms(z)
    a = np.sort(np.abs(z))[: int(math.floor(0.99 * n))]
    return float(np.sqrt(np.mean(a * a) / _TRIM_VAR))


def rms(z):
    return float(np.sqrt(np.mean(z**2))) if len(z) else 0.0
