"""soak: the walking graph, both feet, in real time on the wall clock, measured (docs/graph.md,
"Walking in real time").

    python -m slipsole_tools.soak [--duration 600] [--out out/bench/soak.json] [--no-faults]

Starts, each as its own process: per foot (``/left``, ``/right``) a ``sole_plant`` walking
(gait scenario in ``loop``, the next gait step each pass, floors from ``--floors``,
``clock:=wall``; the right foot starts half a step later), a ``slip_detector`` and a
``valve_controller`` (no ``use_sim_time``: the system clock is the graph's one clock), and a
``bag_record`` of the event and truth topics. A probe node in this process measures, for
``--duration`` s of walking:

- latency from the IMU sample to the controller's decision (``valve_controller/state`` is
  stamped with the slip state's stamp, which is the IMU sample's) and to each valve command
  (its stamp is the IMU sample's too): receive time - stamp, p50 / p99 / max;
- refused inputs: the controllers' and detectors' rejections, the firmware's refusals;
- loss on reliable topics (``slip_state``: published by the detector vs taken by the
  controller; ``valve_controller/state`` and ``valve_command``: published vs received here);
  sensor loss (best effort ``imu``: published by the plant vs processed by the detector);
- the plant's lag behind the wall clock (ticks later than ``lag_limit``), deadline misses;
- per pass (step): floor, the truth's peak slip speed, whether the valves opened;
- memory (RSS) of every process at the start and at the end.

Then (unless ``--no-faults``) a second graph walks 20 s and has each node of the left foot
killed (SIGKILL) and restarted in turn while it walks: the detector (the controller goes SAFE
while its input is missing, and resumes), the controller, the plant, the recorder (its bag
stays readable). Both reports go to ``--out`` (JSON, ``walk`` and ``faults``); the command
prints a summary. A benchmark (``make bench``: ``python -m slipsole_tools.bench --only
soak``), not a test; tests/slipsole_tools/test_soak.py runs a short version.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

FEET = ("left", "right")
SCENARIO = "walk.yaml"
FLOORS = ["dry", "dry", "contaminated"]
HALF_STEP = 0.35  # s: the right foot's start delay (half of a ~0.7 s step)
RECORDED = ("valve_command", "valve_state", "truth")  # the 100 Hz and event topics
TRUTH_RATE = 100.0  # Hz: the truth is for evaluation; 100 Hz is plenty to see a slip


def _executable(pkg: str, exe: str) -> str:
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    if not path.exists():
        raise FileNotFoundError(f"{pkg}/{exe}: no executable at {path}")
    return str(path)


class Proc:
    """One node process (its own session), logs in ``log_dir``."""

    def __init__(self, name, pkg, exe, args, log_dir: Path):
        self.name, self.pkg, self.exe, self.args = name, pkg, exe, list(args)
        self.log_dir = log_dir
        self.proc: subprocess.Popen | None = None
        self.starts = 0

    def start(self):
        self.starts += 1
        suffix = "" if self.starts == 1 else f".{self.starts}"
        self._log = open(self.log_dir / f"{self.name.replace('/', '_')}{suffix}.log", "w")
        self.proc = subprocess.Popen(
            [_executable(self.pkg, self.exe), *self.args],
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        return self

    @property
    def pid(self) -> int:
        assert self.proc is not None
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def rss(self) -> int | None:
        """Resident memory (bytes) of the process and its children."""
        import psutil

        try:
            p = psutil.Process(self.pid)
            return p.memory_info().rss + sum(
                c.memory_info().rss for c in p.children(recursive=True)
            )
        except (psutil.Error, AssertionError):
            return None

    def cpu_s(self) -> float | None:
        """CPU time (user + system, s) of the process and its children so far."""
        import psutil

        try:
            p = psutil.Process(self.pid)
            t = p.cpu_times()
            total = t.user + t.system
            for c in p.children(recursive=True):
                ct = c.cpu_times()
                total += ct.user + ct.system
            return total
        except (psutil.Error, AssertionError):
            return None

    def interrupt(self):
        if self.alive():
            assert self.proc is not None
            self.proc.send_signal(signal.SIGINT)

    def wait(self, timeout=10.0) -> int | None:
        if self.proc is None:
            return None
        try:
            code = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait(5)
        self._log.close()
        return code

    def kill(self):
        if self.alive():
            assert self.proc is not None
            self.proc.kill()
            self.proc.wait(5)
            self._log.close()


def graph(log_dir: Path, bag_dir: Path, floors, scenario=SCENARIO, feet=FEET) -> dict[str, Proc]:
    """The processes of the two-sole graph (not started), by name ('left/sole_plant', ...);
    ``feet`` a subset of FEET for a one-sole graph."""
    procs: dict[str, Proc] = {}
    for i, foot in enumerate(feet):
        ns = ["--ros-args", "-r", f"__ns:=/{foot}"]
        procs[f"{foot}/slip_detector"] = Proc(
            f"{foot}/slip_detector", "slipsole_detector", "slip_detector", ns, log_dir
        )
        procs[f"{foot}/valve_controller"] = Proc(
            f"{foot}/valve_controller", "slipsole_valves", "valve_controller", ns, log_dir
        )
        plant = [
            *ns,
            "-p",
            f"scenario:={scenario}",
            "-p",
            "loop:=true",
            "-p",
            f"walk_floors:=[{','.join(floors)}]",
            "-p",
            "clock:=wall",
            "-p",
            "lockstep:=false",
            "-p",
            "scenario_valves:=false",
            "-p",
            f"truth_rate:={TRUTH_RATE}",
            "-p",
            "wait_for_subscribers:=[imu,wall_strain]",
            "-p",
            "wait_for_publishers:=[valve_command]",
            "-p",
            f"start_delay:={HALF_STEP * i}",
        ]
        procs[f"{foot}/sole_plant"] = Proc(
            f"{foot}/sole_plant", "slipsole_sim", "sole_plant", plant, log_dir
        )
    topics = [f"/{foot}/{t}" for foot in feet for t in RECORDED]
    procs["bag_record"] = Proc(
        "bag_record",
        "slipsole_bags",
        "bag_record",
        ["-o", str(bag_dir), "--topics", *topics],
        log_dir,
    )
    return procs


def percentiles(values) -> dict:
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return {"n": 0, "p50_ms": None, "p99_ms": None, "max_ms": None}
    return {
        "n": int(v.size),
        "p50_ms": float(np.percentile(v, 50) * 1e3),
        "p99_ms": float(np.percentile(v, 99) * 1e3),
        "max_ms": float(v.max() * 1e3),
    }


class Probe:
    """The measuring node: raw subscriptions (cheap), stamps and counts only."""

    def __init__(self, feet=FEET):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        from slipsole_common.rosnode import latched, reliable
        from slipsole_msgs.msg import PlantTruth, RunSummary, ValveCommand, ValveState

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("soak_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.decisions: dict[str, list] = {f: [] for f in feet}  # (recv ns, stamp ns)
        self.commands: dict[str, list] = {f: [] for f in feet}  # dicts
        self.truth: dict[str, list] = {f: [] for f in feet}  # (stamp s, slipping, vx2)
        self.summaries: dict[str, dict] = {}
        self.diag: dict[str, tuple] = {}  # status name -> (level, message, values)
        self.diag_log: list = []  # (wall s, name, level, message) on a change, controllers
        self.measuring = False
        self._subs = []
        for foot in feet:
            self._raw_decisions(foot, ValveState, reliable(1000))
            self._subs.append(
                self.node.create_subscription(
                    ValveCommand,
                    f"/{foot}/valve_command",
                    lambda m, f=foot: self._on_command(f, m),
                    latched(100),
                )
            )
            self._subs.append(
                self.node.create_subscription(
                    PlantTruth,
                    f"/{foot}/truth",
                    lambda m, f=foot: self._on_truth(f, m),
                    reliable(1000),
                )
            )
            self._subs.append(
                self.node.create_subscription(
                    RunSummary,
                    f"/{foot}/sole_plant/run_summary",
                    lambda m, f=foot: self.summaries.__setitem__(f, json.loads(m.json)),
                    latched(1),
                )
            )
        self._subs.append(
            self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 100)
        )

    def _raw_decisions(self, foot, cls, qos):
        from slipsole_bags.types import header_stamp_ns

        box = self.decisions[foot]
        holder: list = []

        def take(data):
            if self.measuring:
                box.append((time.time_ns(), header_stamp_ns(data)))

        def callback(data):
            take(data)
            sub = holder[0]
            with sub.handle:
                for _ in range(1000):
                    got = sub.handle.take_message(sub.msg_type, True)
                    if got is None:
                        break
                    take(got[0])

        sub = self.node.create_subscription(
            cls, f"/{foot}/valve_controller/state", callback, qos, raw=True
        )
        holder.append(sub)
        self._subs.append(sub)

    def _on_command(self, foot, m):
        stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        self.commands[foot].append(
            {
                "received": time.time(),
                "stamp": stamp,
                "sequence": m.sequence,
                "open": m.open,
                "reason": m.reason,
                "measuring": self.measuring,
            }
        )

    def _on_truth(self, foot, m):
        stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        self.truth[foot].append((stamp, bool(m.slipping), float(m.m2_velocity[0])))

    def _on_diag(self, arr):
        for st in arr.status:
            level = int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else st.level
            values = {kv.key: kv.value for kv in st.values}
            old = self.diag.get(st.name)
            self.diag[st.name] = (level, st.message, values)
            if "valve controller" in st.name and (old is None or old[:2] != (level, st.message)):
                self.diag_log.append((time.time(), st.name, level, st.message))

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(0.05, left))

    def wait(self, predicate, timeout, what):
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.02)

    def status(self, name_part: str):
        for name, st in self.diag.items():
            if name_part in name:
                return st
        return None

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


def bag_check(path: Path) -> dict:
    """Whether a bag reads to its end: messages per topic, valve commands decoded, problems."""
    from slipsole_bags.bagio import BagReader

    try:
        with BagReader(path) as reader:
            counts: dict[str, int] = {}
            commands = 0
            for msg in reader.messages():
                name = msg.topic
                counts[name] = counts.get(name, 0) + 1
                if name.endswith("valve_command"):
                    reader.decode(msg)
                    commands += 1
            problems = [f"{p.severity}: {p.text}" for p in reader.problems]
        return {
            "path": str(path),
            "readable": True,
            "counts": counts,
            "valve_commands_decoded": commands,
            "problems": problems,
        }
    except Exception as exc:  # noqa: BLE001 - the figure is whether it reads
        return {"path": str(path), "readable": False, "error": f"{type(exc).__name__}: {exc}"}


def _passes_report(summary: dict, commands: list, truth: list, slip_speed: float) -> dict:
    """Per pass of one foot: floor, peak truth slip speed, valves opened; totals."""
    passes = summary.get("passes", [])
    t = np.array([r[0] for r in truth]) if truth else np.zeros(0)
    slipping = np.array([r[1] for r in truth], bool) if truth else np.zeros(0, bool)
    vx = np.abs(np.array([r[2] for r in truth])) if truth else np.zeros(0)
    opens = [c["stamp"] for c in commands if c["open"]]
    rows = []
    for p in passes:
        t0, t1 = p["t0"], p["t1"]
        if t1 is None:
            continue
        sel = (t >= t0) & (t <= t1)
        peak = float(vx[sel & slipping].max()) if np.any(sel & slipping) else 0.0
        fired = [s for s in opens if t0 <= s <= t1]
        rows.append(
            {
                "index": p["index"],
                "floor": p.get("floor"),
                "gait_step": p.get("gait_step"),
                "truth_samples": int(sel.sum()),
                "peak_slip_speed": peak,
                "slipped": peak > slip_speed,
                "valves_opened": bool(fired),
                "first_open_after_start_s": (min(fired) - t0) if fired else None,
            }
        )
    slips = [r for r in rows if r["slipped"]]
    normal = [r for r in rows if not r["slipped"] and r["floor"] == "dry"]
    return {
        "passes": len(rows),
        "slip_steps": len(slips),
        "slip_steps_acted_on": sum(r["valves_opened"] for r in slips),
        "normal_dry_steps": len(normal),
        "normal_dry_steps_fired": sum(r["valves_opened"] for r in normal),
        "contaminated_steps": sum(r["floor"] == "contaminated" for r in rows),
        "contaminated_steps_fired": sum(
            r["valves_opened"] for r in rows if r["floor"] == "contaminated"
        ),
        "rows": rows,
    }


def run(
    duration: float,
    work: Path,
    faults=(),
    floors=FLOORS,
    startup_timeout: float = 60.0,
    fault_timeout: float = 20.0,
    feet=FEET,
) -> dict:
    """Start the graph in ``work`` (logs, bags), walk ``duration`` s, then kill and restart
    the nodes named in ``faults`` (FAULT_ORDER names) in turn, measure, stop; the report.
    With faults the left foot's figures include the restarts; ``fault_timeout`` bounds each
    wait of the fault phase (a wait that times out is recorded as None); ``feet`` a subset of
    FEET walks only those soles (a fault test on the left sole alone)."""
    from slipsole_valves.controller import ControllerConfig

    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    log_dir = work / "logs"
    log_dir.mkdir(exist_ok=True)
    bag = work / f"bag_{int(time.time())}"
    procs = graph(log_dir, bag, floors, feet=feet)
    report: dict = {
        "duration_s": duration,
        "floors": list(floors),
        "scenario": SCENARIO,
        "machine": {"cpus": os.cpu_count(), "load_avg_start": list(os.getloadavg())},
    }
    probe = Probe(feet)
    try:
        for name, p in procs.items():
            if not name.endswith("sole_plant"):
                p.start()
        for name, p in procs.items():
            if name.endswith("sole_plant"):
                p.start()
        t_start = time.monotonic()
        # the walk has begun when both controllers decide on slip states
        probe.measuring = True
        probe.wait(
            lambda: all(len(probe.decisions[f]) > 50 for f in feet),
            startup_timeout,
            "both controllers deciding on slip states",
        )
        report["startup_s"] = time.monotonic() - t_start
        for name, p in procs.items():
            if not p.alive():
                raise RuntimeError(f"{name} exited at start-up (log in {log_dir})")
        mem_start = {name: p.rss() for name, p in procs.items()}
        cpu_start = {name: p.cpu_s() for name, p in procs.items()}
        t0 = time.time()
        probe.spin(duration)
        t1 = time.time()
        mem_end = {name: p.rss() for name, p in procs.items()}
        cpu_end = {name: p.cpu_s() for name, p in procs.items()}
        report["cpu_cores"] = {
            name: (cpu_end[name] - cpu_start[name]) / (t1 - t0)
            if cpu_end[name] is not None and cpu_start[name] is not None
            else None
            for name in procs
        }
        report["cpu_cores"]["probe (this process)"] = None
        report["memory_bytes"] = {
            name: {
                "start": mem_start[name],
                "end": mem_end[name],
                "growth": (mem_end[name] - mem_start[name])
                if mem_start[name] is not None and mem_end[name] is not None
                else None,
            }
            for name in procs
        }
        report["walked_wall_s"] = t1 - t0
        if faults:
            probe.measuring = False
            report["faults"] = fault_phase(probe, procs, faults, fault_timeout)
        # end: the plants first (their run summaries), then the rest
        for f in feet:
            procs[f"{f}/sole_plant"].interrupt()
        probe.wait(lambda: all(f in probe.summaries for f in feet), 30.0, "the run summaries")
        # the last diagnostics (1 Hz) of the detectors and controllers: once their counts
        # stop changing (a node that lags works through its queue first)
        settle_end = time.monotonic() + 30.0
        last = None
        while time.monotonic() < settle_end:
            probe.spin(2.5)
            now_counts = {
                (k, key): v[2].get(key)
                for k, v in probe.diag.items()
                for key in ("published", "accepted", "rejected_total")
                if key in v[2]
            }
            if now_counts == last:
                break
            last = now_counts
        report["settled"] = now_counts == last
        diag_end = {name: probe.status(f"/{name}:") for name in procs if not name.startswith("bag")}
        # one SIGINT each: the plants have theirs already (a second one while a node exits
        # would end it by the signal)
        codes = {f"{f}/sole_plant": procs[f"{f}/sole_plant"].wait(30.0) for f in feet}
        for name, p in procs.items():
            if name not in codes:
                p.interrupt()
        codes.update({name: p.wait(30.0) for name, p in procs.items() if name not in codes})
        report["exit_codes"] = codes
    finally:
        for p in procs.values():
            p.kill()
        probe.measuring = False

    # ---------------------------------------------------------------- the figures
    stale_limit = ControllerConfig().stale_limit
    per_foot = {}
    for f in feet:
        dec = [(r, s) for r, s in probe.decisions[f] if s is not None]
        inwin = [(r - s) * 1e-9 for r, s in dec if t0 * 1e9 <= r <= t1 * 1e9]
        cmds = [c for c in probe.commands[f] if c["measuring"]]
        cmd_lat = [c["received"] - c["stamp"] for c in cmds]
        summary = probe.summaries.get(f, {})
        det = diag_end.get(f"{f}/slip_detector")
        ctl = diag_end.get(f"{f}/valve_controller")
        det_vals = det[2] if det else {}
        ctl_vals = ctl[2] if ctl else {}
        published = summary.get("published", {})
        det_published = int(det_vals.get("published", 0))
        # every slip state the controller took: accepted, rejected, or before its clock
        ctl_seen = int(ctl_vals.get("accepted", 0)) + int(
            ctl_vals.get("before_clock/slip_state", 0)
        )
        ctl_seen += sum(int(v) for k, v in ctl_vals.items() if k.startswith("rejected/slip_state/"))
        seqs = sorted(c["sequence"] for c in probe.commands[f])
        lag = summary.get("lag", {})
        per_foot[f] = {
            "latency_imu_to_decision": percentiles(inwin),
            "latency_imu_to_valve_command": percentiles(cmd_lat),
            "latency_imu_to_valve_command_at_sole": percentiles(
                summary.get("command_latency_s", [])
            ),
            "commands_on_stale_input": sum(
                1 for c in probe.commands[f] if c["received"] - c["stamp"] > stale_limit
            ),
            "refused": {
                "controller": {k: int(v) for k, v in ctl_vals.items() if k.startswith("rejected/")},
                "controller_before_clock": int(ctl_vals.get("before_clock/slip_state", 0)),
                "detector": int(det_vals.get("rejected", 0)),
                "firmware": summary.get("valve_commands", {}).get("refused"),
            },
            "loss": {
                "imu_sensor_published": published.get("imu"),
                "imu_sensor_processed": det_published,
                "imu_sensor_lost": (published.get("imu", 0) - det_published) if published else None,
                "slip_state_published": det_published,
                "slip_state_taken_by_controller": ctl_seen,
                "slip_state_lost": det_published - ctl_seen,
                "valve_command_sequence_gaps": sum(
                    b - a - 1 for a, b in zip(seqs, seqs[1:]) if b > a + 1
                ),
            },
            "plant": {
                "lag": lag,
                "deadline_misses": summary.get("deadline_misses", {}).get("count"),
                "real_time_factor_achieved": summary.get("real_time_factor_achieved"),
                "sim_time_s": summary.get("sim_time_s"),
                "loops_completed": summary.get("loops_completed"),
            },
            "steps": _passes_report(summary, probe.commands[f], probe.truth[f], 0.2),
        }
    report["feet"] = per_foot
    report["window"] = {"t0": t0, "t1": t1}
    report["bags"] = [bag_check(b) for b in sorted(work.glob(bag.name + "*"))]
    report["machine"]["load_avg_end"] = list(os.getloadavg())
    probe.close()
    from slipsole_common.jsonutil import jsonable

    return jsonable(report)


FAULT_ORDER = ("left/slip_detector", "left/valve_controller", "left/sole_plant", "bag_record")
SAFE = 4  # slipsole_msgs/ValveState.SAFE


def _controller(probe, foot="left"):
    return probe.status(f"/{foot}/valve_controller:")


def _is_safe(st) -> bool:
    return st is not None and st[0] == 2 and st[1].startswith("SAFE")


def fault_phase(probe, procs: dict, order=FAULT_ORDER, timeout: float = 20.0) -> dict:
    """Kill (SIGKILL) and restart each node of the left foot in turn while both walk; what the
    left controller did meanwhile. Never raises on a node that misbehaves: every outcome is
    recorded (timed out waits as None)."""
    from slipsole_valves.controller import ControllerConfig

    cfg = ControllerConfig()
    out = {}
    for name in order:
        p = procs[name]
        row: dict = {}
        n_cmd = len(probe.commands["left"])
        n_dec = len(probe.decisions["left"])
        probe.measuring = True  # decisions are counted from here
        t_kill = time.time()
        p.kill()
        row["killed_at"] = t_kill
        if name == "bag_record":
            row["bag_after_sigkill"] = bag_check(Path(p.args[p.args.index("-o") + 1]))
            p.args[p.args.index("-o") + 1] += "_restarted"
        else:
            # input missing (detector or plant dead) -> SAFE; a dead controller cannot tell
            if name != "left/valve_controller":
                row["safe_after_s"] = _wait_for(
                    probe, lambda: _is_safe(_controller(probe)), timeout, t_kill
                )
            else:
                probe.spin(cfg.detector_timeout * 2)
        t_restart = time.time()
        newest = max((st for _, st in probe.decisions["left"][n_dec:] if st), default=0)
        newest = max(
            newest, max((st for _, st in probe.decisions["left"][:n_dec] if st), default=0)
        )
        p.start()
        row["restarted_at"] = t_restart
        # new decisions (on verdicts newer than any before the restart, not the backlog)
        row["decisions_resumed_after_s"] = _wait_for(
            probe,
            lambda n=n_dec, w=newest: (
                sum(1 for _, st in probe.decisions["left"][n:] if st and st > w) >= 50
            ),
            60.0,
            t_restart,
        )
        # out of SAFE again: needs recovery_count fresh slip states
        row["not_safe_after_s"] = _wait_for(
            probe, lambda: not _is_safe(_controller(probe)), timeout, t_restart
        )
        cmds = probe.commands["left"][n_cmd:]
        row["opens_while_input_missing"] = sum(
            1 for c in cmds if c["open"] and t_kill <= c["received"] <= t_restart
        )
        row["commands"] = len(cmds)
        row["max_command_age_s"] = max((c["received"] - c["stamp"] for c in cmds), default=None)
        out[name] = row
    return out


def _wait_for(probe, predicate, timeout, since) -> float | None:
    """Seconds from ``since`` (wall) until ``predicate``; None if it did not happen in time."""
    try:
        probe.wait(predicate, timeout, "")
    except TimeoutError:
        return None
    return time.time() - since


def print_summary(report: dict) -> None:
    for f, r in report["feet"].items():
        d, c = r["latency_imu_to_decision"], r["latency_imu_to_valve_command"]
        print(
            f"{f}: IMU->decision p50 {d['p50_ms']} ms p99 {d['p99_ms']} ms max {d['max_ms']} ms "
            f"(n {d['n']}); IMU->valve_command n {c['n']} p50 {c['p50_ms']} max {c['max_ms']}; "
            f"refused {r['refused']}; loss {r['loss']}; plant {r['plant']}"
        )
        s = r["steps"]
        print(
            f"  steps {s['passes']}: slips {s['slip_steps']} acted on "
            f"{s['slip_steps_acted_on']}; normal dry {s['normal_dry_steps']} fired "
            f"{s['normal_dry_steps_fired']}"
        )
    for name, m in report["memory_bytes"].items():
        cpu = report["cpu_cores"].get(name)
        print(
            f"  {name}: RSS {m['start']} -> {m['end']} ({m['growth']}), "
            f"CPU {cpu if cpu is None else round(cpu, 3)} cores"
        )


def bench(duration: float, out: Path, faults: bool = True, floors=FLOORS) -> dict:
    """The benchmark: a ``duration`` s walk, then (``faults``) a second graph that walks 20 s
    and has each node of FAULT_ORDER killed and restarted; both reports in ``out`` (JSON)."""
    work = out.parent / "soak_work"
    report = {"walk": run(duration, work / "walk", floors=floors)}
    print_summary(report["walk"])
    if faults:
        report["faults"] = run(20.0, work / "faults", faults=FAULT_ORDER, floors=floors)
        for name, row in report["faults"]["faults"].items():
            print(f"  killed {name}: {row}")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out}")
    return report


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="soak", description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=600.0, help="walking time, wall s")
    p.add_argument("--out", type=Path, default=Path("out/bench/soak.json"))
    p.add_argument(
        "--no-faults", action="store_true", help="skip the kill-and-restart of each node"
    )
    p.add_argument("--floors", default=",".join(FLOORS), help="floor schedule, comma-separated")
    args = p.parse_args(argv)
    bench(args.duration, args.out, not args.no_faults, args.floors.split(","))
    return 0


if __name__ == "__main__":
    sys.exit(main())
