"""Campaign throughput: gait steps per second per core, one process vs the campaign on 1 and 2
dask workers, and the plant's real-time factor on the full thesis slip with sensors.

Every figure is measured in one run, side by side, in wall time and in CPU time (the machine
is shared: wall-clock rates fall with the load, CPU-time rates much less; CPU time is the
running thread's, ``time.thread_time``, in one process and in each task on a worker). A "step" is the
detector campaign's task: one stance through the plant, the sensors the detector reads, the slip
detector and the valve controller's firing rule (``campaign_tasks.detector_step``).

    python -m slipsole_tools.campaign_bench --steps 40
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from . import campaign as C
from . import campaign_tasks as CT


def _warm(n=2):
    CT.run_chunk("detector", CT.detector_tasks({"n_slips": 1, "n_normal": 1}, 99)[:n])


def one_process(steps: int, seed: int = 0) -> dict:
    """The detector tasks in a plain loop in this process (after a warm-up)."""
    _warm()
    tasks = CT.detector_tasks({"n_slips": steps // 2, "n_normal": steps - steps // 2}, seed)
    t0, c0 = time.perf_counter(), time.thread_time()
    CT.run_chunk("detector", tasks)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    return {
        "steps": len(tasks),
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "steps_per_s": len(tasks) / wall,
        "steps_per_cpu_s": len(tasks) / cpu,
    }


def on_cluster(steps: int, workers: int, chunk: int, seed: int = 0) -> dict:
    """The same tasks as a campaign on a LocalCluster of ``workers`` (1 thread each); the
    cluster is started and every worker warmed before the clock starts, so the time is the
    campaign's: scheduling, the tasks, the Parquet chunks and the manifest."""
    import logging

    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    try:
        with Client(cluster) as client:
            client.run(_warm)
            spec = {"n_slips": steps // 2, "n_normal": steps - steps // 2}
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                m = C.run(
                    "detector",
                    Path(tmp) / "c",
                    seed,
                    spec,
                    chunk=chunk,
                    scheduler=cluster.scheduler_address,
                    progress=False,
                    log=lambda s: None,
                )
                wall = time.perf_counter() - t0
    finally:
        cluster.close()
    cpu = sum(c["worker_cpu_seconds"] for c in m["chunks"].values())
    busy = sum(c["worker_seconds"] for c in m["chunks"].values())
    n = m["n_tasks"]
    return {
        "workers": workers,
        "steps": n,
        "chunk": chunk,
        "wall_seconds": wall,
        "worker_cpu_seconds": cpu,
        "worker_busy_seconds": busy,
        "steps_per_s": n / wall,
        "steps_per_s_per_worker": n / wall / workers,
        "steps_per_cpu_s": n / cpu,
    }


def plant_realtime(repeats: int = 5) -> dict:
    """The full thesis slip (scenarios/thesis_slip_1mps.yaml) with every sensor at 1 kHz."""
    from slipsole_sim.plant import Plant
    from slipsole_sim.scenarios import load_scenario, package_share
    from slipsole_sim.sensors import sample_all, sensor_suite_from_dict

    sc = load_scenario(package_share("scenarios", "thesis_slip_1mps.yaml"))
    setup = sc.setup
    suite = sensor_suite_from_dict({}, "sensors")
    sample_all(Plant(setup).run(), suite, setup.params, seed=0)  # warm-up
    walls, cpus, kwalls, kcpus = [], [], [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        r = Plant(setup).run()
        t1, c1 = time.perf_counter(), time.thread_time()
        sample_all(r, suite, setup.params, seed=0)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.thread_time() - c0)
        kwalls.append(t1 - t0)
        kcpus.append(c1 - c0)
    sim = setup.duration
    return {
        "scenario": sc.name,
        "simulated_seconds": sim,
        "repeats": repeats,
        "realtime_factor": sim / statistics.median(walls),
        "realtime_factor_cpu": sim / statistics.median(cpus),
        "realtime_factor_kernel": sim / statistics.median(kwalls),
        "realtime_factor_kernel_cpu": sim / statistics.median(kcpus),
    }


def bench(steps: int = 40, chunk: int = 5) -> dict:
    out = {
        "step": "plant + the sensors the detector reads (IMU, orientation, wall strain) + slip "
        "detector + valve controller firing rule"
    }
    print(f"campaign: {steps} gait steps in one process ...", file=sys.stderr, flush=True)
    out["one_process"] = one_process(steps)
    for w in (1, 2):
        print(f"campaign: the same on {w} dask worker(s) ...", file=sys.stderr, flush=True)
        out[f"workers_{w}"] = on_cluster(steps, w, chunk)
    print("campaign: plant on the full thesis slip with sensors ...", file=sys.stderr, flush=True)
    out["plant"] = plant_realtime()
    one, w1, w2 = out["one_process"], out["workers_1"], out["workers_2"]
    out["ratio_1_worker_to_one_process"] = w1["steps_per_s"] / one["steps_per_s"]
    out["scaling_2_to_1_workers"] = w2["steps_per_s"] / w1["steps_per_s"]
    return out


def report(b: dict) -> str:
    one, w1, w2, p = b["one_process"], b["workers_1"], b["workers_2"], b["plant"]
    lines = [
        f"  gait steps ({b['step']}), {one['steps']} steps:",
        f"    {'':18s} {'steps/s wall':>13s} {'per worker':>11s} {'steps/CPU-s':>12s}",
        f"    {'one process':18s} {one['steps_per_s']:13.1f} {one['steps_per_s']:11.1f} "
        f"{one['steps_per_cpu_s']:12.1f}",
    ]
    for w in (w1, w2):
        lines.append(
            f"    {'campaign, ' + str(w['workers']) + ' worker' + 's' * (w['workers'] > 1):18s} "
            f"{w['steps_per_s']:13.1f} {w['steps_per_s_per_worker']:11.1f} "
            f"{w['steps_per_cpu_s']:12.1f}"
        )
    lines += [
        f"    1 worker / one process {b['ratio_1_worker_to_one_process']:.2f}; 2 workers / 1 "
        f"worker {b['scaling_2_to_1_workers']:.2f} (target: >= 200 steps/s per core)",
        f"  plant, {p['scenario']} with every sensor: {p['realtime_factor']:.0f}x real time wall "
        f"({p['realtime_factor_cpu']:.0f}x CPU time; kernel only {p['realtime_factor_kernel']:.0f}x"
        f" wall, {p['realtime_factor_kernel_cpu']:.0f}x CPU; target >= 300x)",
    ]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--chunk", type=int, default=5)
    ap.add_argument("--out", default="out/bench/campaign.json")
    a = ap.parse_args(argv)
    b = bench(a.steps, a.chunk)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(b, indent=2))
    print(report(b))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
