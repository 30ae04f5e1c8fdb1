"""`make bench`: benchmarks as scripts, printed as ratios measured side by side in one run.

Writes out/bench/plant.json, graph.json (with the detector trade-off's bars,
detector_tradeoff.json/.png), bags.json, population.json (the detector and the
valve controller on the realistic population, population_eval.py), convergence.json (the
plant's step-size study), campaign.json (gait steps per second: one process vs the campaign on
1 and 2 dask workers), calibrate.json (the calibration workflow's confusion matrix; ``--quick``: one seed,
one noise level) and calibrate_filtered_noise.json (the same, one seed and level, with the
noise low-passed at 100 Hz). Timings are medians over repeats on this machine; the machine is noisy,
so every figure that matters is a ratio (simulated time over wall time) measured here.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

from slipsole_sim.plant import Plant
from slipsole_sim.scenarios import load_scenario, package_share


def _median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), ts


def bench_plant(repeats: int = 7) -> dict:
    from slipsole_sim.sensors import sample_all, sensor_suite_from_dict
    from slipsole_tools import reproduce

    sc = load_scenario(package_share("scenarios", "thesis_slip_1mps.yaml"))
    setup = sc.setup
    suite = sensor_suite_from_dict({}, "sensors")  # every sensor on at its default 1 kHz
    # warm-up: numba's cached compile and the sensor filter design
    r = Plant(setup).run()
    sample_all(r, suite, setup.params, seed=0)

    def kernel_only():
        Plant(setup).run()

    def with_sensors():
        res = Plant(setup).run()
        sample_all(res, suite, setup.params, seed=0)

    t_kernel, _ = _median_time(kernel_only, repeats)
    t_full, all_full = _median_time(with_sensors, repeats)
    sim = setup.duration
    reproduce.fig418_grid(reproduce.default_sole())  # warm-up
    t_sweep, _ = _median_time(lambda: reproduce.fig418_grid(reproduce.default_sole()), 3)
    out = {
        "scenario": sc.name,
        "simulated_seconds": sim,
        "sub_models": "post-buckled walls, 4 bladders of isothermal air, Lohm valves with "
        "Haaland tubes, check-valve refill, Flores contacts (ground and inner), "
        "two-surface Coulomb friction with stiction",
        "sensors": "imu (accel+gyro), strain, wrench, pressure, force plate, load cell at 1 kHz",
        "wall_seconds_kernel": t_kernel,
        "wall_seconds_with_sensors": t_full,
        "realtime_factor_kernel": sim / t_kernel,
        "realtime_factor": sim / t_full,
        "realtime_factor_worst_of_repeats": sim / max(all_full),
        "sweep_grid": f"{len(reproduce.FIG_MASSES)} masses x {len(reproduce.FIG_HEIGHTS)} heights",
        "sweep_seconds": t_sweep,
        "repeats": repeats,
        "compiled_path": "numba njit(cache=True) fixed-step RK4 kernel; one Python call per run",
    }
    return out


def _plant_node_rtf(scenario: str, commandable: bool, env: dict) -> float:
    """Real-time factor the sole_plant node achieves at real_time_factor 0 (run summary)."""
    import re
    import subprocess

    from ament_index_python.packages import get_package_prefix

    exe = str(Path(get_package_prefix("slipsole_sim")) / "lib" / "slipsole_sim" / "sole_plant")
    cmd = [
        exe,
        "--ros-args",
        "-p",
        f"scenario:={scenario}",
        "-p",
        "real_time_factor:=0.0",
        "-p",
        "exit_when_done:=true",
        "-p",
        "lockstep:=false",
    ]
    holder = None
    if commandable:  # someone can command the valves: the node steps one tick at a time
        import rclpy

        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        holder = rclpy.create_node("bench_commander", context=ctx)
        from slipsole_msgs.msg import ValveCommand

        holder.create_publisher(ValveCommand, "valve_command", 10)
        cmd += ["-p", "wait_for_publishers:=[valve_command]"]
    else:
        cmd += ["-p", "autostart:=true"]
    try:
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    finally:
        if holder is not None:
            holder.destroy_node()
            rclpy.shutdown(context=ctx)
    m = re.search(r"run summary: .* \(x([0-9.]+)\)", out.stdout + out.stderr)
    if not m:
        raise RuntimeError(f"sole_plant gave no run summary: {out.stderr[-2000:]}")
    return float(m.group(1))


def bench_graph(slips=200, normal=10000, imu_seconds=60.0) -> dict:
    """Detector quality (batch cores, no DDS), 1 kHz Imu latency, plant node headroom."""
    import os

    import domain_coordinator

    from slipsole_tools import detector_eval
    from slipsole_tools import latency_bench as latency

    print(f"graph: detector on {slips} slips and {normal} normal steps (batch) ...", flush=True)
    m, _, _ = detector_eval.evaluate(slips, normal, 0, progress=False)
    out = {
        "slips": m["slips"],
        "normal_steps": m["normal_steps"],
        "detected_before_critical": m["detected_before_critical"],
        "latency_median_s": m["latency_median_s"],
        "latency_p95_s": m["latency_p95_s"],
        "false_alarms_per_10k_steps": m["false_alarms_per_10k_steps"],
        "detector_eval_seconds": m["wall_seconds"],
    }
    with domain_coordinator.domain_id() as dom:
        env = dict(os.environ, ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        os.environ.update(ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        print(f"graph: 1 kHz Imu between two processes for {imu_seconds:g} s ...", flush=True)
        out.update(latency.measure(imu_seconds, 1000.0))
        print("graph: plant node headroom (real_time_factor 0, all sensors 1 kHz) ...", flush=True)
        out["plant_headroom"] = _plant_node_rtf("thesis_slip_1mps.yaml", False, env)
        out["plant_headroom_commandable"] = _plant_node_rtf("thesis_slip_1mps.yaml", True, env)
    out["plant_headroom_note"] = (
        "free-running (nobody can command the valves): sensor-bank "
        "calls batched; commandable: one 1 ms tick per step"
    )
    return out


def bench_bags_section(seconds: float = 60.0) -> dict:
    """Replay timing, recorder losses (slipsole_tools.bags_bench) and offline evaluation speed."""
    from slipsole_tools import bags_bench as bb
    from slipsole_tools.evaluate import evaluate_bag

    print(
        f"bags: replay at rate 1.0 while recording four 1 kHz topics for {seconds:g} s ...",
        flush=True,
    )
    out = {"replay_record": bb.bench_bags(seconds)}
    bag = Path(__file__).resolve().parents[3] / "bags" / "slip_not_stopped"
    if not bag.exists():
        from slipsole_sim.scenarios import package_share

        bag = package_share("..", "..", "..", "bags", "slip_not_stopped")
    print(
        f"bags: offline evaluation of {bag.name} and of it tiled to {seconds:g} s ...", flush=True
    )
    with tempfile.TemporaryDirectory() as tmp:
        long_bag = Path(tmp) / "tiled"
        tiled = bb.tile_bag(bag, long_bag, seconds)
        runs = {"recorded": bag, "tiled": long_bag}
        res = {}
        for key, b in runs.items():
            reps = [evaluate_bag(b, None, mass=70.0, figure=False) for _ in range(3)]
            best = max(reps, key=lambda r: r["realtime_factor"])
            res[key] = {
                "bag": str(bag)
                if key == "recorded"
                else f"{bag.name} repeated {tiled['repetitions']}x ({tiled['messages']} messages)",
                "data_seconds": best["data_seconds"],
                "realtime_factor": best["realtime_factor"],
                "realtime_factor_cores_only": best["realtime_factor_cores"],
                "read_seconds": best["read_seconds"],
                "evaluate_seconds": best["evaluate_seconds"],
                "detection_times_s_first": best["detection_time_s"],
                "actuations": len([c for c in best["valve_commands"] if c["open"]]),
            }
    out["offline_evaluation"] = {
        **res["tiled"],
        "streams": "every recorded topic: 1 kHz imu, wall_strain, ground_wrench, truth, "
        "slip_state, 4 bladder pressures, valve_state, clock, diagnostics",
        "short_bag": res["recorded"],
        "note": "best of 3 in-process runs (after a first warm-up run compiled/loaded the "
        "kernels); the short bag's factor includes the per-bag fixed cost of opening "
        "it (metadata, definitions) over only 0.63 s of data",
    }
    rr = out["replay_record"]
    out["replay_p99_timing_error_s"] = (
        rr.get("replay_timing_error_ms", {}).get("p99") or math.nan
    ) * 1e-3
    out["recorder_lost"] = rr.get("lost_total")
    out["offline_evaluation_realtime_factor"] = res["tiled"]["realtime_factor"]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench")
    ap.add_argument(
        "--only",
        choices=[
            "plant",
            "graph",
            "bags",
            "calibrate",
            "convergence",
            "population",
            "soak",
            "campaign",
            "detector",
        ],
        default=None,
    )
    ap.add_argument(
        "--workers", type=int, default=2, help="calibration: candidate fits in parallel (2 cores)"
    )
    ap.add_argument("--quick", action="store_true", help="small counts (a smoke run)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.only in (None, "plant"):
        print(
            "plant: full thesis slip with every sub-model and all sensors at 1 kHz ...", flush=True
        )
        p = bench_plant()
        (out / "plant.json").write_text(json.dumps(p, indent=2))
        print(
            f"  realtime factor {p['realtime_factor']:.0f}x with sensors "
            f"({p['realtime_factor_kernel']:.0f}x kernel only; target >= 100x)"
        )
        print(f"  Fig. 4.18 sweep ({p['sweep_grid']}): {p['sweep_seconds']:.2f} s (target <= 10 s)")
        print(f"wrote {out / 'plant.json'}")
    if a.only in (None, "graph"):
        kw = dict(slips=20, normal=200, imu_seconds=5.0) if a.quick else {}
        g = bench_graph(**kw)
        (out / "graph.json").write_text(json.dumps(g, indent=2))
        print(
            f"  detector: {g['detected_before_critical'] * 100:.1f} % of {g['slips']} slips "
            f"before 0.5 m/s; latency median {g['latency_median_s'] * 1e3:.1f} ms, p95 "
            f"{g['latency_p95_s'] * 1e3:.1f} ms; {g['false_alarms_per_10k_steps']:.2f} false "
            f"alarms per 10k of {g['normal_steps']} normal steps"
        )
        print(
            f"  imu: p99 {g['imu_latency_p99_s'] * 1e3:.2f} ms, lost {g['imu_lost']} of "
            f"{g['imu_messages']} (target p99 <= 2 ms, none lost)"
        )
        print(
            f"  plant node: {g['plant_headroom']:.1f}x real time free-running, "
            f"{g['plant_headroom_commandable']:.1f}x commandable (target >= 5x)"
        )
        print(f"wrote {out / 'graph.json'}")
    if a.only in (None, "detector"):
        # issue 9: the firing policy's trade-off (sim + real walks), merged into graph.json
        from slipsole_tools import detector_bench

        kw = ["--slips", "20", "--normal", "100"] if a.quick else []
        detector_bench.main([*kw, "--out", str(out), "--workers", str(a.workers)])
    if a.only in (None, "bags"):
        b = bench_bags_section(5.0 if a.quick else 60.0)
        (out / "bags.json").write_text(json.dumps(b, indent=2, default=float))
        rr = b["replay_record"]
        print(
            f"  replay timing p99 {b['replay_p99_timing_error_s'] * 1e3:.3f} ms "
            f"(target <= 1 ms); recorder lost {b['recorder_lost']} of "
            f"{4 * rr['published_per_topic']} (target 0)"
        )
        oe = b["offline_evaluation"]
        print(
            f"  offline evaluation {b['offline_evaluation_realtime_factor']:.1f}x real time "
            f"over {oe['data_seconds']:.1f} s of a recorded slip tiled (cores alone "
            f"{oe['realtime_factor_cores_only']:.1f}x; target >= 100x); the 0.63 s bag "
            f"itself {oe['short_bag']['realtime_factor']:.1f}x with opening it"
        )
        print(f"wrote {out / 'bags.json'}")
    if a.only in (None, "population"):
        from slipsole_tools import population_eval as pe

        n = 100 if a.quick else 2000
        print(
            f"population: {n} steps (speed, body mass, floors icy to dry; rolling foot, IMU "
            "errors) through the detector and the valve controller cores ...",
            flush=True,
        )
        t0 = time.perf_counter()
        pm = pe.metrics(pe.run(n, seed=0, errors=pe.ImuErrorModel(), workers=a.workers))
        pm.update({"seed": 0, "wall_seconds": time.perf_counter() - t0, "workers": a.workers})
        (out / "population.json").write_text(json.dumps(pm, indent=2, default=float))
        d, nd = pm["dangerous"], pm["not_dangerous"]
        print(
            f"  dangerous: {d['fired_before_05'] * 100:.1f} % of {d['steps']} fired before "
            f"0.5 m/s, firing latency median {d['fire_latency_median_s'] * 1e3:.1f} ms; "
            f"normal and recoverable: {nd['fired_per_10k']:.0f} firings per 10k of "
            f"{nd['steps']} (95 % upper {nd['fired_per_10k_upper95']:.0f})"
        )
        print(f"wrote {out / 'population.json'}")
    if a.only in (None, "convergence"):
        from slipsole_tools import convergence

        print(
            "convergence: the benchmark rigs at dt 0.2 / 0.1 / 0.067 / 0.05 / 0.025 ms "
            "against 6.25 us ...",
            flush=True,
        )
        c = convergence.study()
        (out / "convergence.json").write_text(json.dumps(c, indent=2))
        for rig, r in c.items():
            row = r["steps"]["0.2000 ms"]["channels"]
            worst = max(row.items(), key=lambda kv: kv[1]["rms_over_noise"])
            print(
                f"  {rig}: at 0.2 ms worst {worst[0]} {worst[1]['rms']:.3g} RMS "
                f"({worst[1]['rms_over_noise']:.2f} of its sensor noise)"
            )
        print(f"wrote {out / 'convergence.json'}")
    if a.only in (None, "campaign"):
        from . import campaign_bench

        print(
            "campaign: gait steps per second, one process vs 1 and 2 dask workers ...", flush=True
        )
        cb = campaign_bench.bench(steps=10 if a.quick else 40)
        (out / "campaign.json").write_text(json.dumps(cb, indent=2))
        print(campaign_bench.report(cb))
        print(f"wrote {out / 'campaign.json'}")
    if a.only in (None, "calibrate"):
        from .calibrate_bench import bench_calibrate

        kw = dict(seeds=(0,), noise_scales=(1.0,)) if a.quick else {}
        print(
            "calibrate: confusion matrix (every catalogue effect, no effect, outside the "
            f"catalogue) over seeds and noise levels, {a.workers} workers ...",
            flush=True,
        )
        c = bench_calibrate(workers=a.workers, progress=True, out=out / "calibrate.json", **kw)
        i, f, u = c["identification"], c["false_positive"], c["outside_unexplained"]
        pw, hw, sp = c["parameters_within_5pct"], c["holdout_within_10pct"], c["seconds_per_run"]
        print(
            f"  named right {i['named_right']}/{i['runs_gap_ge_2_noise']} (gap >= 2 noise); "
            f"false positives {f['named_something']}/{f['runs']}; outside unexplained "
            f"{u['unexplained']}/{u['runs']}; parameters within 5 % {pw['within']}/{pw['runs']}; "
            f"held-out within 10 % of the noise floor {hw['within']}/{hw['runs']} "
            f"({c['holdout_within_10pct_white_noise']['within']} against the white noise "
            f"alone, no allowance for the DAQ's jitter)"
        )
        tf, tn = c["holdout_within_10pct_true_floor"], c["holdout_within_10pct_true_noise"]
        ne = c["noise_floor_estimate"]
        print(
            f"  against the generator's truth: held-out within 10 % of what a perfect model "
            f"leaves {tf['within']}/{tf['runs']}, of the added noise alone "
            f"{tn['within']}/{tn['runs']}; noise floor estimated within 10 % on "
            f"{100 * ne.get('within_10pct', 0):.1f} % of {ne.get('channels', 0)} channels"
        )
        print(
            f"  seconds per run median {sp['median']:.1f}, worst {sp['max']:.1f} (target <= 60); "
            f"total {c['seconds_total']:.0f} s"
        )
        print(f"wrote {out / 'calibrate.json'}")
        # the same on noise low-passed at 100 Hz (one seed, one level: 17 runs; the full
        # matrix: python -m slipsole_tools.calibrate_bench --noise-cutoff 100)
        print(
            "calibrate: the same with noise through a 100 Hz filter (one seed, one noise "
            "level) ...",
            flush=True,
        )
        cc = bench_calibrate(
            seeds=(0,),
            noise_scales=(1.0,),
            noise_cutoff_hz=100.0,
            workers=a.workers,
            progress=True,
            out=out / "calibrate_filtered_noise.json",
        )
        i, f, u = cc["identification"], cc["false_positive"], cc["outside_unexplained"]
        tf = cc["holdout_within_10pct_true_floor"]
        print(
            f"  filtered noise: named right {i['named_right']}/{i['runs_gap_ge_2_noise']}; "
            f"false positives {f['named_something']}/{f['runs']} (no_discrepancy "
            f"{cc['confusion'].get('none', {}).get('no_discrepancy', 0)}/{f['runs']}); "
            f"outside unexplained {u['unexplained']}/{u['runs']}; held-out within 10 % of "
            f"what a perfect model leaves {tf['within']}/{tf['runs']}"
        )
        print(f"wrote {out / 'calibrate_filtered_noise.json'}")
    if a.only in (None, "soak"):
        from slipsole_tools import soak

        minutes = 0.5 if a.quick else 10.0
        print(
            f"soak: both feet walking in real time for {minutes:g} min, then each node "
            "killed and restarted ...",
            flush=True,
        )
        soak.bench(minutes * 60.0, out / "soak.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
