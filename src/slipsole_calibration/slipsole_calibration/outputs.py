"""Writing a calibration's results: report.json (``Report.to_dict``), report.md, overlay.png
and the calibrated parameter files (calibrated_sole.yaml, a ROS params file the core and the
plant node load; calibrated_scenario.yaml; calibrated_sensors.yaml for a sensor delay).
"""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

from slipsole_sim.params import SoleParams, load_sole_params, ros_params_yaml
from slipsole_sim.scenarios import default_sole, update_dataclass

from .effects import CATALOGUE
from .measured import MeasuredRun
from .report import Report


def calibrated_sole(run: MeasuredRun, effects: list) -> SoleParams:
    """The set-up's sole (sole_file or config/sole.yaml, plus the scenario's overrides) with
    the named plant effects (``NamedEffect``) switched on at their fitted values."""
    sc = run.scenario_doc.get("scenario", {})
    sole = load_sole_params(sc["sole_file"]) if sc.get("sole_file") else default_sole()
    update_dataclass(sole, copy.deepcopy(sc.get("sole") or {}), "scenario.sole")
    for e in effects:
        if e.kind == "plant":
            CATALOGUE[e.name].apply(sole, e.parameters)
    return sole.validate("calibrated")


def write_outputs(report: Report, runs: list, out: Path) -> dict:
    """report.json, report.md, overlay.png and the calibrated parameter files.

    Sets ``report.files`` ({what: path}; a figure that fails is a warning, not a lost
    report) and returns it."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    if not report.bad_input:
        files.update(write_calibrated(report, runs[0], out))
        try:
            overlay_figure(report, out / "overlay.png")
            files["overlay"] = str(out / "overlay.png")
        except Exception as exc:  # noqa: BLE001 - a figure problem must not lose the report
            report.warnings.append(f"overlay figure failed: {exc}")
    report.files = files
    (out / "report.json").write_text(report.to_json(indent=2))
    (out / "report.md").write_text(markdown_report(report))
    files["report"] = str(out / "report.json")
    return files


def write_calibrated(report: Report, run: MeasuredRun, out: Path) -> dict:
    """calibrated_sole.yaml, calibrated_scenario.yaml (the run's scenario on the calibrated
    sole, with the sensor delays named) and, for a sensor delay, calibrated_sensors.yaml."""
    files = {}
    sole = calibrated_sole(run, report.effects)
    (out / "calibrated_sole.yaml").write_text(
        "# Calibrated by `calibrate` (docs/calibration.md): verdict "
        f"{report.verdict}; effects: "
        f"{', '.join(e.name for e in report.effects) or 'none'}\n" + ros_params_yaml(sole)
    )
    files["sole"] = str(out / "calibrated_sole.yaml")
    doc = copy.deepcopy(run.scenario_doc)
    doc.pop("measurement", None)
    sc = doc["scenario"]
    sc.pop("sole", None)
    sc["sole_file"] = "calibrated_sole.yaml"
    sensors = copy.deepcopy(sc.get("sensors") or {})
    delays = {}
    for e in report.effects:
        if e.kind == "sensor":
            s = e.sensor
            base = float((sensors.get(s) or {}).get("delay", 0.0))
            sensors.setdefault(s, {})["delay"] = base + e.parameters["delay"]
            delays[s] = sensors[s]["delay"]
    if sensors:
        sc["sensors"] = sensors
    (out / "calibrated_scenario.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    files["scenario"] = str(out / "calibrated_scenario.yaml")
    if delays:
        (out / "calibrated_sensors.yaml").write_text(
            yaml.safe_dump({"sensors": {s: {"delay": d} for s, d in delays.items()}})
        )
        files["sensors"] = str(out / "calibrated_sensors.yaml")
    return files


def markdown_report(report: Report | dict) -> str:
    """report.md: the report (or report.json's dict) as a Markdown page."""
    r = report.to_dict() if isinstance(report, Report) else report
    L = ["# Calibration report", "", f"verdict: **{r['verdict']}**", ""]
    if r["verdict"] == "bad_input":
        L += ["The run was not fitted:", ""] + [
            f"- {d['code']}: {d['message']}" for d in r["diagnoses"]
        ]
        return "\n".join(L) + "\n"
    for e in r["effects"]:
        ps = ", ".join(
            f"{p} = {v:.4g} {e['units'].get(p, '')} (95 % CI "
            f"{e['ci'][p][0]:.4g} .. {e['ci'][p][1]:.4g})"
            if p in e["ci"]
            else f"{p} = {v:.4g} {e['units'].get(p, '')} (fixed)"
            for p, v in e["parameters"].items()
        )
        L.append(f"- **{e['name']}**" + (f" on {e['sensor']}" if "sensor" in e else "") + f": {ps}")
    for w in r["warnings"]:
        L.append(f"- warning: {w}")
    L += [
        "",
        "## Residual per channel (RMS, channel units)",
        "",
        "| channel | noise floor | before | after | held-out before | held-out after |",
        "|---|---|---|---|---|---|",
    ]
    for n in r["rms_before"]:
        L.append(
            f"| {n} | {r['noise_floor'][n]:.4g} | {r['rms_before'][n]:.4g} | "
            f"{r['rms_after'][n]:.4g} | {r['holdout_rms_before'].get(n, float('nan')):.4g} | "
            f"{r['holdout_rms_after'].get(n, float('nan')):.4g} |"
        )
    L += [
        "",
        f"held out: {r['holdout_source']}",
        "",
        "## Per phase (RMS / noise floor)",
        "",
        "| channel | phase | samples | before | after |",
        "|---|---|---|---|---|",
    ]
    for n, rows in r["phases"].items():
        for ph, d in rows.items():
            L.append(
                f"| {n} | {ph} | {d['n']} | {d['ratio_before']:.2f} | "
                f"{(d['ratio_after'] or 0):.2f} |"
            )
    L += [
        "",
        "## Candidates (ranked by BIC)",
        "",
        "| candidate | dBIC | rms/noise | held-out rms/noise | explains | parameters |",
        "|---|---|---|---|---|---|",
    ]
    for c in r["candidates"]:
        if "bic" not in c:
            L.append(f"| {c['name']} | | | | | {c['status']} |")
            continue
        ps = ", ".join(f"{k.split('.', 1)[1]}={v:.4g}" for k, v in c["parameters"].items())
        L.append(
            f"| {c['name']} | {c['delta_bic']:.1f} | {c['rms_ratio']:.3f} | "
            f"{c['holdout_ratio']:.3f} | {'yes' if c['explains'] else 'no'} | {ps} |"
        )
    L += [
        "",
        f"time offset: {', '.join(f'{v * 1e3:.2f} ms' for v in r['time_offset_s'])}; "
        f"run time {r['seconds']:.1f} s",
        "",
    ]
    return "\n".join(L) + "\n"


def overlay_figure(report: Report, path: Path) -> None:
    """Measured vs model before and after, and the residuals, for the most telling channels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    traces = report.traces
    ratio_before, ratio_after = report.ratio_before, report.ratio_after
    if ratio_before is None or ratio_after is None:
        raise ValueError("the overlay needs a fitted report (ratio_before, ratio_after)")
    ranked = sorted(traces, key=lambda n: -ratio_before[n])
    names = [n for n in ranked if ratio_before[n] > 1.1][:4] or ranked[:1]
    fig, axes = plt.subplots(2, len(names), figsize=(4.2 * len(names), 6.0), squeeze=False)
    for j, n in enumerate(names):
        tr = traces[n]
        ax = axes[0, j]
        ax.plot(tr.t, tr.measured, color="0.6", lw=0.6, label="measured")
        ax.plot(tr.t, tr.before, color="tab:red", lw=1.0, label="model before")
        ax.plot(tr.t, tr.after, color="tab:blue", lw=1.0, ls="--", label="model after")
        ax.set_title(n, fontsize=9)
        ax.set_ylabel(tr.unit)
        if j == 0:
            ax.legend(fontsize=7)
        ax = axes[1, j]
        ax.plot(
            tr.t,
            tr.residual_before,
            color="tab:red",
            lw=0.5,
            label=f"before: rms {ratio_before[n]:.2f} x floor",
        )
        ax.plot(
            tr.t,
            tr.residual_after,
            color="tab:blue",
            lw=0.5,
            label=f"after: rms {ratio_after[n]:.2f} x floor",
        )
        ax.axhline(1, color="k", lw=0.5, ls=":")
        ax.axhline(-1, color="k", lw=0.5, ls=":")
        ax.set_ylabel("residual / floor")
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=7)
    eff = ", ".join(e.name for e in report.effects) or "none"
    fig.suptitle(f"calibration: {report.verdict} ({eff})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def print_table(report: Report) -> None:
    print(markdown_report(report))
