"""The sole_plant node's own parameters (ROS-free): the run, its pacing, frames, start-up.

The node also declares every ``SoleParams`` field as ``sole.<section>.<field>`` (defaults:
config/sole.yaml). Both come from the schema (``slipsole_common.schema``): the node's ROS
parameter descriptors, their validation and docs/parameters.md.
"""

from __future__ import annotations

from dataclasses import dataclass

from slipsole_common.schema import param

DEFAULT_SCENARIO = "thesis_slip_1mps.yaml"


@dataclass
class SolePlantConfig:
    """The sole_plant node's parameters besides ``sole.*`` (read-only, read at start)."""

    scenario: str = param(
        DEFAULT_SCENARIO,
        nonempty=True,
        desc="scenario YAML: a path, or a file name in the package share "
        "scenarios/ directory (docs/scenarios.md)",
    )
    scenario_valves: bool = param(
        True,
        desc="keep the scenario's own valve events and speed "
        "trigger (false: only valve_command actuates: "
        "closed-loop runs)",
    )
    real_time_factor: float = param(
        1.0, lo=0.0, hi=1000.0, desc="sim seconds per wall second; 0 = as fast as possible"
    )
    lockstep: bool = param(
        True,
        desc="do not run more than lockstep_period beyond the newest "
        "stamps on lockstep_topics (topics that have publishers)",
    )
    lockstep_topics: list[str] = param(
        ["slip_state", "valve_controller/state"],
        desc="topics whose stamps pace the plant in lockstep; "
        "'name' for the known ones (slip_state: SlipState, "
        "*state: ValveState) or 'name:pkg/msg/Type' (any "
        "message with a std_msgs/Header)",
    )
    lockstep_timeout: float = param(
        0.5,
        unit="s",
        lo=0.001,
        hi=3600.0,
        desc="wall time to wait for a lockstep topic before continuing without it (WARN)",
    )
    lockstep_period: float = param(
        0.0,
        unit="s",
        lo=0.0,
        hi=1.0,
        desc="a sample may lead the newest lockstep stamp by this; 0 = the IMU sample period",
    )
    firmware_latency: float = param(
        0.002,
        unit="s",
        lo=0.0,
        hi=1.0,
        desc="from a valve command's stamp to its application (the sole MCU path)",
    )
    max_command_lead: float = param(
        1.0,
        unit="s",
        lo=0.0,
        hi=3600.0,
        desc="a command stamped further ahead of the plant is refused",
    )
    empty_pressure_band: float = param(
        1000.0,
        unit="Pa",
        lo=0.0,
        hi=1e6,
        desc="a vented bladder within this band of atmospheric pressure is empty",
    )
    publish_truth: bool = param(True, desc="publish the plant truth (evaluation only)")
    truth_rate: float = param(
        1000.0,
        unit="Hz",
        lo=1.0,
        hi=100000.0,
        desc="rate of the truth topic (resampled from the recorded rows)",
    )
    publish_clock: bool = param(True, desc="publish /clock (the graph's sim time source)")
    time_offset: float = param(
        0.0, unit="s", lo=0.0, hi=1e9, desc="added to sim time in every stamp and on /clock"
    )
    imu_frame: str = param("sole_imu_link", desc="frame_id of imu")
    sole_frame: str = param("sole_link", desc="frame_id of wall_strain and ground_wrench")
    bladder_frame_prefix: str = param(
        "bladder_", desc="frame_id of bladder_<i>/pressure is prefix + i"
    )
    world_frame: str = param("world", desc="frame_id of truth")
    force_plate_frame: str = param("force_plate_link", desc="frame_id of force_plate")
    load_cell_frame: str = param("load_cell_link", desc="frame_id of load_cell")
    autostart: bool = param(
        False,
        desc="start stepping at once; false: wait for "
        "wait_for_subscribers / wait_for_publishers (at most "
        "wait_timeout)",
    )
    wait_for_subscribers: list[str] = param(
        ["imu"],
        desc="topics that must have a subscriber before "
        "the run starts (unless autostart); "
        "'topic>=N' for N of them (graph count, our "
        "own subscriptions included)",
    )
    wait_for_publishers: list[str] = param(
        [],
        desc="topics that must have a publisher before "
        "the run starts (unless autostart), e.g. "
        "[valve_command]; 'topic>=N' for N "
        "(matched publishers for the topics this "
        "node subscribes)",
    )
    wait_timeout: float = param(
        30.0,
        unit="s",
        lo=0.0,
        hi=1e6,
        desc="wall time to wait for them; then start anyway (WARN); 0 = wait forever",
    )
    exit_when_done: bool = param(
        False, desc="at the end of the scenario publish the run summary and exit 0"
    )
    loop: bool = param(
        False,
        desc="restart the scenario at its end (time keeps increasing); a gait scenario "
        "walks: each pass is the next gait step (a new draw), on the next of walk_floors",
    )
    walk_floors: list[str] = param(
        [],
        desc="gait scenario in loop: the floor of pass i is walk_floors[i mod n] (dry | "
        "contaminated); empty: the scenario's floor on every pass",
    )
    clock: str = param(
        "sim",
        choices=["sim", "wall"],
        desc="stamp source. sim: sim time from 0 (+ time_offset), published on /clock, the "
        "other nodes on use_sim_time. wall: the system clock, as a real sole: the first "
        "sample is stamped with the wall time the run starts, paced at real time "
        "(real_time_factor 1.0, lockstep false), no /clock, the other nodes without "
        "use_sim_time; a lag behind the wall clock is counted (lag_limit)",
    )
    start_delay: float = param(
        0.0,
        unit="s",
        lo=0.0,
        hi=3600.0,
        desc="wall time from the start conditions to the first sample (the second foot of "
        "a walk starts half a step later)",
    )
    lag_limit: float = param(
        0.005,
        unit="s",
        lo=0.0,
        hi=10.0,
        desc="clock wall: a sample published more than this after its stamp is lagging "
        "(counted, diagnostics WARN, run summary)",
    )
    max_batch: int = param(
        20,
        unit="ticks",
        lo=1,
        hi=1000,
        desc="clock ticks simulated per sensor-bank call while nobody can "
        "command the valves (speed); 1 in closed loop",
    )
    diagnostics_period: float = param(
        1.0,
        unit="s",
        lo=0.01,
        hi=3600.0,
        desc="wall time between /diagnostics messages (plus on change)",
    )
