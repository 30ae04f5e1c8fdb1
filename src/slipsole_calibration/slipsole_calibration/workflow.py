"""The calibration workflow on measured runs: ``calibrate(runs, holdout, opts) -> Report``.

The steps, in order (docs/calibration.md):

1. ``_check_inputs``: the checks that need no model (missing channels, no data);
2. ``_run_models``: one ``RunModel`` per run (the scenario's set-up, the run's sensors);
3. ``_align_baseline``: simulate the current model, align it (time offset), label the test's
   phases and diagnose the input against it (units, clipping, wrong rig);
4. ``_numerical_floors``: the model's own numerical error, added to each noise floor;
5. ``_fit_baseline``: the baseline's offsets by least squares, its residuals and the
   discrepancies above the floor;
6. ``_select``: fit every applicable catalogue effect, rank by BIC, polish the best, try a
   second on top where one leaves a gap, warn where two cannot be told apart;
7. ``_before_after`` and ``_held_out``: residuals per channel and phase before and after, on
   the fitted runs and on held-out runs (or the held-out blocks of the fitted run);
8. ``_traces``: the samples overlay.png draws.

Every step fills a part of the ``Report`` (plain data, ``report``); ``outputs`` writes it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from slipsole_sim.params import ParameterError

from .candidates import fine_polish, fit_candidates, pair_specs, polish, single_specs
from .criteria import discrepancies, significant
from .diagnosis import diagnose, match_check
from .effects import CATALOGUE
from .fit import FitPool, fit_spec
from .options import Options, log
from .problem import Problem, Spec, free_params, noise_correlation_factor, soft_l1
from .report import Candidate, ChannelTrace, Diagnosis, NamedEffect, PhaseRow, Report
from .run_model import HOLDOUT_REFINE, RunModel


def calibrate(runs: list, holdout: list | None = None, opts: Options | None = None) -> Report:
    """The whole workflow on MeasuredRuns; returns the report (what report.json holds)."""
    opts = opts or Options()
    t_start = time.perf_counter()
    holdout = holdout or []
    report = Report(runs=[r.source for r in runs], holdout_runs=[r.source for r in holdout])
    diags = _check_inputs(runs + holdout)
    if diags:
        return _bad(report, diags, opts)
    try:
        models, hmodels = _run_models(runs, holdout, opts)
    except ParameterError as exc:
        return _bad(report, [Diagnosis("scenario", None, str(exc))], opts)
    types = {m.scenario.type for m in models + hmodels}
    if len({(m.scenario.type, m.scenario.name) for m in models + hmodels}) > 1 and len(types) > 1:
        report.warnings.append("the runs are of different set-ups: " + ", ".join(sorted(types)))
    log(
        opts,
        f"{len(models)} run(s), {sum(len(m.names) for m in models)} channels; "
        f"baseline simulation and alignment",
    )
    offsets0, diags = _align_baseline(models, runs, hmodels, holdout, opts)
    if diags:
        return _bad(report, diags, opts)
    _numerical_floors(models, hmodels, opts, report)
    prob = Problem(models, opts, noise_correlation_factor(models))
    xb, base = _fit_baseline(prob, offsets0, report, opts)
    with FitPool(opts.workers) as pool:
        sel = _select(pool, prob, base, xb, report, opts, t_start)
    report.verdict = sel.verdict
    spec, x, st = sel.final
    report.effects = _named_effects(spec, st["values"], sel.chosen[0]["ci"] if sel.chosen else {})
    report.time_offset_baseline_s = report.time_offset_s
    report.time_offset_s = [
        float(v) for v in np.asarray(x[len(free_params(spec)) :]) * prob.off_scale
    ]
    _before_after(report, base, st)
    _held_out(report, hmodels, holdout, spec, x, base, st, opts)
    report.biases = {n: d["bias"] for n, d in st["channels"][0].items()}
    report.candidates = [
        _candidate(c)
        for c in sorted(sel.candidates, key=lambda c: (c.get("bic") is None, c.get("bic") or 0.0))
    ]
    report.bic_baseline = base["bic"]
    report.correlation_factor = prob.correlation_factor
    report.notes = [n for r in runs for n in r.notes]
    report.seconds = time.perf_counter() - t_start
    report.traces = _traces(models[0], base, st)
    log(
        opts,
        f"verdict: {report.verdict}"
        + (f" -- {', '.join(e.name for e in report.effects)}" if report.effects else "")
        + f" ({report.seconds:.1f} s)",
    )
    return report


# ---------------------------------------------------------------------------- input
def _check_inputs(runs: list) -> list:
    """Diagnoses that need no model (``diagnosis.diagnose`` without one)."""
    diags = []
    for r in runs:
        diags += diagnose(r, None)
    return diags


def _run_models(runs: list, holdout: list, opts: Options):
    models = [RunModel(r, opts, f"run{i}") for i, r in enumerate(runs)]
    hmodels = [RunModel(r, opts, f"holdout{i}") for i, r in enumerate(holdout)]
    return models, hmodels


def _bad(report: Report, diags: list, opts: Options) -> Report:
    report.verdict = "bad_input"
    report.diagnoses = diags
    for d in diags:
        log(opts, f"BAD INPUT ({d.code}): {d.message}")
    return report


# ---------------------------------------------------------------------------- baseline
def _align_baseline(models, runs, hmodels, holdout, opts):
    """Simulate the baseline of every run, align it by cross-correlation, label its phases and
    diagnose the run against it. Returns (offsets of the fitted runs, diagnoses)."""
    offsets0 = []
    diags = []
    for k, (m, r) in enumerate(zip(models + hmodels, runs + holdout)):
        truth, setup = m.simulate(())
        d0 = m.coarse_offset(truth, setup)
        if k < len(models):
            offsets0.append(d0)
        pred = m.predict(truth, setup, d0, {})
        m.labels = m.phase_of_samples(truth, setup)
        diags += diagnose(r, m, pred) or match_check(m, pred, opts)
    return np.array(offsets0), diags


def _numerical_floors(models, hmodels, opts, report: Report) -> None:
    """Each run's floor gets the model's numerical error (the fitting step may be refined)."""
    report.model_numerical_error = {}
    for m in models + hmodels:
        ne = m.numerical_floor(opts)
        if m is models[0]:
            report.model_numerical_error = ne
            report.fit_dt = m.fit_dt


def _fit_baseline(prob: Problem, offsets0, report: Report, opts: Options):
    """The baseline (no effect): its time offsets fitted, its statistics and discrepancies."""
    models = prob.models
    base_fit = fit_spec(prob, Spec(), offsets0)
    xb = np.array(base_fit["x"])
    base = prob.stats(Spec(), xb, [m.labels for m in models])
    report.noise_floor = {n: models[0].sigma[n] for n in models[0].names}
    report.time_offset_s = [float(v) for v in xb[-len(models) :] * prob.off_scale]
    report.discrepancies = discrepancies(base, models, opts)
    log(
        opts,
        "baseline: "
        + ", ".join(f"{n} {d['ratio']:.2f}x noise" for n, d in base["channels"][0].items()),
    )
    return xb, base


# ---------------------------------------------------------------------------- selection
@dataclass
class _Selection:
    verdict: str
    final: tuple  # (spec, x, stats) of the final model
    chosen: list = field(default_factory=list)  # [candidate] named (at most one: a pair is one)
    candidates: list = field(default_factory=list)  # every candidate fitted or skipped


def _select(
    pool: FitPool,
    prob: Problem,
    base: dict,
    xb: np.ndarray,
    report: Report,
    opts: Options,
    t_start: float,
) -> _Selection:
    """Which effect (or pair) explains the runs: the verdict and the final model."""
    models = prob.models
    discrepancies = report.discrepancies or []
    quiet = not discrepancies
    log(
        opts,
        (
            "no channel or phase above its floor; "
            if quiet
            else f"discrepancy in {', '.join(sorted({d.channel for d in discrepancies}))}; "
        )
        + f"fitting {len(opts.effects)} candidate effects",
    )
    base_cost = float(np.sum(soft_l1(prob.fit_vector(Spec(), xb), opts.f_scale)))
    candidates = fit_candidates(
        pool,
        prob,
        single_specs(models, opts),
        xb[-len(models) :] * prob.off_scale,
        {},
        base,
        opts,
        t_start,
        ref_cost=base_cost,
    )
    ranked = sorted([c for c in candidates if significant(c, base, opts)], key=lambda c: c["bic"])
    sel = _Selection(
        "no_discrepancy" if quiet else "unexplained", (Spec(), xb, base), candidates=candidates
    )
    if not ranked:
        return sel
    best = ranked[0]
    if quiet:
        # naming needs a discrepancy: a better BIC with every channel and phase within its
        # floor (a gain error of a few per cent, a model error) is a candidate, not a finding
        report.closest_candidate = best["key"]
        report.warnings.append(
            f"{best['key']} lowers the BIC by {-best['delta_bic']:.1f} but no channel or phase "
            f"of the baseline is above its floor: reported as a candidate, not named"
        )
        return sel
    if not best["explains"]:
        # polish the best before judging it: more evaluations from its solution
        pol = polish(prob, best, base, opts)
        if pol is not None and pol["bic"] < best["bic"]:
            log(opts, f"  polished {best['key']}: rms {pol['ratio']:.3f}x noise")
            sel.candidates = [pol if c is best else c for c in sel.candidates]
            ranked = [pol if c is best else c for c in ranked]
            best = pol
    if best["explains"]:
        sel.chosen = [best]
        sel.verdict = "explained"
    elif opts.max_effects >= 2:
        pc = _second_effect(pool, prob, best, ranked, base, opts, t_start)
        sel.candidates += pc
        if pc and pc[0]["explains"] and pc[0]["bic"] < best["bic"] - opts.min_delta_bic:
            sel.chosen = [pc[0]]
            sel.verdict = "explained"
    if not sel.chosen:
        if sel.verdict == "unexplained":
            report.closest_candidate = best["key"]
        return sel
    chosen = sel.chosen[0]
    sel.final = (chosen["spec"], np.array(chosen["x"]), chosen["stats"])
    _confounded(chosen, ranked, sel.candidates, report, opts)
    num_err = report.model_numerical_error
    assert num_err is not None  # set by _numerical_floors before the selection
    fine = fine_polish(prob, chosen, base, opts, num_err)
    if fine is not None:
        sel.chosen = [fine]
        sel.final = (fine["spec"], np.array(fine["x"]), fine["stats"])
        report.refit_dt = models[0].setup.params.integrator.dt
    return sel


def _second_effect(pool, prob, best, ranked, base, opts, t_start) -> list:
    """Pairs: the best single effect plus each other one with evidence of its own, fitted from
    the best's solution; the fitted pairs ranked by BIC."""
    log(opts, f"{best['key']} alone leaves a gap; trying a second effect on top")
    evidence = {c["key"] for c in ranked}
    pairs = [p for p in pair_specs(best, prob.models, opts) if p.key().split("+", 1)[1] in evidence]
    cost1 = float(np.sum(soft_l1(prob.fit_vector(best["spec"], np.array(best["x"])), opts.f_scale)))
    nf1 = len(free_params(best["spec"]))
    pc = fit_candidates(
        pool,
        prob,
        pairs,
        np.array(best["x"][nf1:]) * prob.off_scale,
        best["values_raw"],
        base,
        opts,
        t_start,
        ref_cost=cost1,
    )
    return sorted(
        [c for c in pc if c.get("bic") is not None and not c.get("pruned")], key=lambda c: c["bic"]
    )


def _confounded(chosen, ranked, candidates, report: Report, opts: Options) -> None:
    """Warn about every other candidate that explains the runs about as well (BIC within
    ``confound_bic``): this data cannot tell them apart."""
    for c in ranked + [
        c
        for c in candidates
        if "+" in c["key"] and c.get("bic") is not None and not c.get("pruned")
    ]:
        if c is chosen or not c["explains"] or c["key"] == chosen["key"]:
            continue
        if c["bic"] - chosen["bic"] < opts.confound_bic:
            report.warnings.append(
                f"{chosen['key']} and {c['key']} cannot be told apart on this "
                f"data (BIC {chosen['bic']:.1f} vs {c['bic']:.1f}, held-out "
                f"rms {chosen['holdout_ratio']:.3f} vs {c['holdout_ratio']:.3f} "
                f"x noise): a run that excites them differently would"
            )
            if report.confounded_with is None:
                report.confounded_with = []
            report.confounded_with.append(c["key"])


# ---------------------------------------------------------------------------- before / after
def _before_after(report: Report, base: dict, st: dict) -> None:
    """The first fitted run's residuals before and after, per channel and phase."""
    b, a = base["channels"][0], st["channels"][0]
    report.rms_before = {n: d["rms"] for n, d in b.items()}
    report.rms_after = {n: d["rms"] for n, d in a.items()}
    report.ratio_before = {n: d["ratio"] for n, d in b.items()}
    report.ratio_after = {n: d["ratio"] for n, d in a.items()}
    report.phases = _phase_table(b, a)


def _held_out(report: Report, hmodels, holdout, spec, x, base, st, opts) -> None:
    """Held out: the held-out runs if given, else the held-out blocks of the fitted run."""
    b, a = base["channels"][0], st["channels"][0]
    if hmodels:
        hb = _holdout_eval(hmodels, Spec(), np.array([]), opts)
        ha = _holdout_eval(hmodels, spec, x[: len(free_params(spec))], opts)
        report.holdout_rms_before = {n: d["rms_all"] for n, d in hb[0].items()}
        report.holdout_rms_after = {n: d["rms_all"] for n, d in ha[0].items()}
        report.holdout_ratio_before = {n: d["ratio_all"] for n, d in hb[0].items()}
        report.holdout_ratio_after = {n: d["ratio_all"] for n, d in ha[0].items()}
        report.holdout_noise_floor = {n: hmodels[0].sigma[n] for n in hmodels[0].names}
        report.holdout_measurement_floor = {n: d["measurement_floor"] for n, d in ha[0].items()}
        report.holdout_ratio_measurement_floor = {
            n: d["ratio_measurement_floor"] for n, d in ha[0].items()
        }
        report.holdout_source = "held-out run " + holdout[0].source
        report.holdout_phases = _phase_table(hb[0], ha[0])
    else:
        report.holdout_rms_before = {n: d["holdout_rms"] for n, d in b.items()}
        report.holdout_rms_after = {n: d["holdout_rms"] for n, d in a.items()}
        report.holdout_ratio_before = {n: d["holdout_ratio"] for n, d in b.items()}
        report.holdout_ratio_after = {n: d["holdout_ratio"] for n, d in a.items()}
        report.holdout_source = (
            f"held-out blocks of the fitted run (every "
            f"{opts.holdout_every}th {opts.block * 1e3:.0f} ms block)"
        )
    report.holdout_ratio_after_max = max(report.holdout_ratio_after.values(), default=None)
    report.holdout_part_rms_after = {n: d["holdout_rms"] for n, d in a.items()}


def _holdout_eval(hmodels, spec: Spec, u: np.ndarray, opts) -> list:
    """The held-out runs with the fitted effects; only their own offset and biases refitted.

    The held-out runs are simulated with a quarter of the fitting step: the fit may use the
    step whose numerical error the floor allows for, but the verdict on a run the fit never
    saw should not be limited by the integrator (contact onsets, stick/slip events)."""
    for m in hmodels:
        m.refine(HOLDOUT_REFINE)
    prob = Problem(hmodels, opts, correlation_factor=1.0)

    def fun(off):
        return prob.fit_vector(spec, np.concatenate([u, off]))

    offs = []
    for m in hmodels:
        truth, setup = m.simulate(prob.split(spec, np.concatenate([u, np.zeros(len(hmodels))]))[0])
        offs.append(m.coarse_offset(truth, setup))
    offs = np.array(offs) / prob.off_scale
    lo = -np.ones(len(hmodels))
    r = least_squares(
        fun,
        np.clip(offs, lo + 1e-9, -lo - 1e-9),
        bounds=(lo, -lo),
        loss=opts.loss,
        f_scale=opts.f_scale,
        diff_step=3e-3,
        max_nfev=20,
    )
    st = prob.stats(spec, np.concatenate([u, r.x]), [m.labels for m in hmodels])
    return st["channels"]


# ---------------------------------------------------------------------------- report parts
def _named_effects(spec: Spec, values: dict, ci: dict) -> list:
    out = []
    for name, sensor in spec.effects:
        eff = CATALOGUE[name]
        v = eff.full_values(values.get((name, sensor), {}))
        out.append(
            NamedEffect(
                name=name,
                parameters={p: float(x) for p, x in v.items()},
                ci={p: [float(a), float(b)] for p, (a, b) in ci.get((name, sensor), {}).items()},
                units={p.name: p.unit for p in eff.params},
                fitted=[p.name for p in eff.fitted],
                kind=eff.kind,
                model=eff.model,
                evidence=eff.evidence,
                sensor=sensor,
            )
        )
    return out


def _phase_table(before: dict, after: dict) -> dict:
    out = {}
    for n, d in before.items():
        rows = {}
        for ph, pd in d.get("phases", {}).items():
            pa = after[n].get("phases", {}).get(ph, {})
            rows[ph] = PhaseRow(
                n=pd["n"],
                rms_before=pd["rms"],
                rms_after=pa.get("rms"),
                ratio_before=pd["ratio"],
                ratio_after=pa.get("ratio"),
            )
        out[n] = rows
    return out


def _candidate(c: dict) -> Candidate:
    if c.get("bic") is None:
        return Candidate(c["key"], "skipped: " + c["skipped"] if c.get("skipped") else "failed")
    if c.get("pruned"):
        return Candidate(
            c["key"],
            "no improvement on its grid: not fitted further",
            nfev=c["nfev"],
            seconds=c["seconds"],
        )
    vals = {}
    for (n, _s), pv in c["values_raw"].items():
        vals.update({f"{n}.{p}": float(v) for p, v in pv.items() if CATALOGUE[n].param(p).fit})
    ci = {}
    for (n, _s), pv in c["ci"].items():
        ci.update({f"{n}.{p}": [float(a), float(b)] for p, (a, b) in pv.items()})
    return Candidate(
        c["key"],
        bic=c["bic"],
        delta_bic=c["delta_bic"],
        rms_ratio=c["ratio"],
        holdout_ratio=c["holdout_ratio"],
        explains=c["explains"],
        parameters=vals,
        ci=ci,
        nfev=c["nfev"],
        seconds=c["seconds"],
        at_bound=c.get("at_bound"),
    )


def _traces(m: RunModel, base: dict, st: dict) -> dict:
    """{channel: ChannelTrace} of the first fitted run, before (baseline) and after."""
    ev_b, ev_a = base["ev"][0], st["ev"][0]
    out = {}
    for n in m.names:
        out[n] = ChannelTrace(
            unit=m.channels_by_name[n].unit,
            t=m.t[n],
            measured=m.meas[n],
            before=ev_b[0][n] + ev_b[1][n][1],
            after=ev_a[0][n] + ev_a[1][n][1],
            residual_before=ev_b[1][n][0],
            residual_after=ev_a[1][n][0],
        )
    return out
