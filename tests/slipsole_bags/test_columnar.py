"""The fast path of offline evaluation gives what the per-message path gives.

Columnar CDR decoding (slipsole_bags.columnar) against rosbags' per-message decoding on
every shipped and upstream bag; the compiled detector pass against the streaming API; the
monitor's batch input against its per-sample input; a tiled long bag evaluated end to end.
"""

from pathlib import Path

import numpy as np
import pytest
from bagutil import FIXTURES, REG, T0, UPSTREAM, S, header, sensor_qos, write_bag

from slipsole_bags.bagio import BagReader, BagWriter
from slipsole_bags.columnar import Columns
from slipsole_detector.detector import DetectorConfig, InputError, SlipDetector
from slipsole_detector.impulse import FrictionImpulseMonitor

BAGS = Path(__file__).resolve().parents[2] / "bags"
ALL_BAGS = sorted(p for p in BAGS.iterdir() if p.is_dir() and p.name != "scenarios") + [
    FIXTURES / n for n in UPSTREAM
]


def _same(a, b):
    """Equal values; rosbags gives ``byte`` arrays as int8, ROS 2 means uint8 (octet)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype == object or b.dtype == object:
        if a.ndim == 0 or b.ndim == 0:  # a message object (per-message path on both sides)
            return a.ndim == b.ndim and a.item() == b.item()
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if a.shape != b.shape:
        return False
    if {a.dtype, b.dtype} == {np.dtype(np.int8), np.dtype(np.uint8)}:
        return np.array_equal(a.view(np.uint8), b.view(np.uint8))
    return np.array_equal(a, b, equal_nan=a.dtype.kind == "f")


def _reference(reader):
    objs = {}
    for m, o in reader.decoded():
        ts, os_ = objs.setdefault(m.topic, ([], []))
        ts.append(m.stamp_ns)
        os_.append(o)
    return {name: Columns.from_objects(name, "", ts, os_) for name, (ts, os_) in objs.items()}


@pytest.mark.parametrize("bag", ALL_BAGS, ids=lambda p: p.name)
def test_columns_equal_the_per_message_decode(bag):
    with BagReader(bag) as r:
        cols = r.columns()
        ref = _reference(r)
    assert ref or bag.name == "sqlite3-test_bag_for_seek"  # its type has no definition
    for name, want in ref.items():
        got = cols[name]
        assert np.array_equal(got.log_time, want.log_time), name
        assert got.paths == want.paths, name
        for path in want._num:
            assert _same(got.num(path), want.num(path)), (name, path)
        for path in want._text:
            assert got.text(path) == want.text(path), (name, path)


def test_layouts_that_change_mid_stream_and_per_message_strings(tmp_path):
    """A frame id that changes, a strain array that grows, a detail string per message: the
    messages fall into several layouts (or the per-message path) and still decode right."""

    def strain(i):
        k = 3 if i < 40 else 4
        return S["slipsole_msgs/msg/WallStrain"](
            header(i, "sole_link" if i % 50 else "other"),
            np.arange(k) * 1e-4 + i,
            [f"g{j}_axial" for j in range(k)],
        )

    from bagutil import valve_state

    topics = {
        "/wall_strain": ("slipsole_msgs/msg/WallStrain", strain, "best_effort"),
        "/valve_state": ("slipsole_msgs/msg/ValveState", valve_state, "reliable"),
    }
    write_bag(tmp_path / "b", n=120, topics=topics)
    with BagReader(tmp_path / "b") as r:
        cols = r.columns()
        ref = _reference(r)
    ws = cols["/wall_strain"]
    frames = ws.text_per_message("header.frame_id")
    assert frames[0] == "other" and frames[1] == "sole_link" and frames.count("other") == 3
    assert ws.num("strain")[0].tolist() == pytest.approx([0.0, 1e-4, 2e-4])
    assert len(ws.num("strain")[100]) == 4
    for name in ref:
        for path in ref[name]._num:
            assert _same(cols[name].num(path), ref[name].num(path)), (name, path)
    assert cols["/valve_state"].text_per_message("detail")[7] == "state 7"


def test_big_endian_cdr_is_decoded(tmp_path):
    reg_msg = S["geometry_msgs/msg/WrenchStamped"](
        header(5),
        S["geometry_msgs/msg/Wrench"](
            S["geometry_msgs/msg/Vector3"](1.5, -2.0, 700.25),
            S["geometry_msgs/msg/Vector3"](0.0, 0.5, 0.0),
        ),
    )
    be = bytes(
        REG.store.serialize_cdr(reg_msg, "geometry_msgs/msg/WrenchStamped", little_endian=False)
    )
    with BagWriter(tmp_path / "be") as w:
        tid = w.add_topic(
            "/w",
            "geometry_msgs/msg/WrenchStamped",
            msgdef=REG.msgdef("geometry_msgs/msg/WrenchStamped")[0],
            qos=[sensor_qos("reliable")],
        )
        for i in range(3):
            w.write(tid, T0 + i, be)
    with BagReader(tmp_path / "be") as r:
        c = r.columns()["/w"]
    assert c.num("wrench.force.z").tolist() == [700.25] * 3
    assert c.num("wrench.force.x").tolist() == [1.5] * 3


def _steps(n_imu=400, seed=3):
    """IMU and strain streams of a stance with a forward push, plus a NaN, a repeated stamp
    and a pitch-less stretch (what the batch path must treat as the streaming one does)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_imu) * 1e-3
    acc = np.column_stack(
        [np.where((t > 0.15) & (t < 0.3), 3.0, 0.0), np.zeros(n_imu), np.full(n_imu, 9.81)]
    ) + rng.normal(0, 0.05, (n_imu, 3))
    gyr = rng.normal(0, 0.02, (n_imu, 3))
    pitch = rng.normal(0, 0.01, n_imu)
    has_pitch = np.ones(n_imu, bool)
    has_pitch[300:] = False
    acc[120, 0] = np.nan
    t[200] = t[199]  # out of order (equal stamp)
    ts = np.arange(n_imu) * 1e-3
    strain = np.column_stack([np.full(n_imu, -0.35), np.full(n_imu, -0.33)])
    strain[50] = [np.nan, -0.3]
    return t, acc, gyr, pitch, has_pitch, ts, strain


def test_compiled_batch_equals_the_streaming_detector():
    t, acc, gyr, pitch, has_pitch, ts, strain = _steps()
    cfg = DetectorConfig(body_mass=70.0)
    stream = SlipDetector(cfg)
    rows = []
    j = 0
    for i in range(len(t)):
        while j < len(ts) and ts[j] <= t[i]:
            try:
                stream.on_strain(ts[j], strain[j])
            except InputError:
                pass
            j += 1
        try:
            e = stream.on_imu(t[i], acc[i], gyr[i], pitch[i] if has_pitch[i] else None)
            rows.append(
                (
                    e.slipping,
                    e.slip_velocity,
                    e.estimated_normal_force,
                    e.velocity,
                    e.onset_stamp,
                    e.confidence,
                )
            )
        except InputError:
            rows.append(None)
    batch = SlipDetector(cfg)
    res = batch.run(t, acc, gyr, pitch, ts, strain, has_pitch=has_pitch)
    assert [r is not None for r in rows] == res["accepted"].tolist()
    assert (
        batch.rejected
        == stream.rejected
        == {"non-finite imu sample": 1, "out-of-order imu stamp": 1, "non-finite strain sample": 1}
    )
    got = [
        (
            bool(res["slipping"][i]),
            res["slip_velocity"][i],
            res["estimated_normal_force"][i],
            res["velocity"][i],
            res["onset_stamp"][i],
            res["confidence"][i],
        )
        for i in range(len(t))
        if res["accepted"][i]
    ]
    want = [r for r in rows if r is not None]
    assert np.array_equal(np.array(got, float), np.array(want, float), equal_nan=True)
    assert any(r[0] for r in want), "the push is detected as a slip"


def test_monitor_batch_input_equals_per_sample_input():
    rng = np.random.default_rng(1)
    tw = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 3000))
    fn = 700 + 300 * np.sin(tw * 7)
    fh = 0.2 * fn + rng.normal(0, 5, tw.size)
    fn[10] = np.nan
    tw[20] = tw[19]
    tw[30] = tw[25]  # out of order
    v = np.clip(np.sin(tw * 3), 0, None)
    acts = [0.8, 1.9]
    one = FrictionImpulseMonitor(70.0, 0.25)
    for a, b, c, d in zip(tw, fn, fh, v):
        one.add_wrench(a, b, c)
        one.add_velocity(a, d)
    many = FrictionImpulseMonitor(70.0, 0.25)
    many.add_wrench_batch(tw, fn, fh)
    many.add_velocity_batch(tw, v)
    for m in (one, many):
        for a in acts:
            m.mark_actuation(a)
    assert many.rejected == one.rejected and one.rejected["out_of_order_wrench"] == 2
    assert [r.to_dict() for r in many.reports()] == [r.to_dict() for r in one.reports()]


def test_tiled_long_bag_evaluates_every_slip(tmp_path):
    from slipsole_tools.bags_bench import tile_bag
    from slipsole_tools.evaluate import evaluate_bag

    info = tile_bag(BAGS / "slip_not_stopped", tmp_path / "tiled", seconds=2.0)
    assert info["repetitions"] == 3
    one = evaluate_bag(BAGS / "slip_not_stopped", None, figure=False)
    rep = evaluate_bag(tmp_path / "tiled", None, figure=False)
    opens = [c["stamp"] for c in rep["valve_commands"] if c["open"]]
    period = (info["seconds"] + 0.1) / 3
    # the first repetition fires where the single bag does; the later ones within 2 samples
    # of it: the detector keeps the attitude error and gyro bias learned at the earlier rests
    assert opens[0] == pytest.approx(one["actuation_command_s"], abs=1e-6)
    assert opens == pytest.approx(
        [one["actuation_command_s"] + k * period for k in range(3)], abs=2.001e-3
    )
    assert len(rep["impulse_reports"]) == 3 and rep["refused"] == one["refused"]
    assert rep["samples"]["imu"] == 3 * one["samples"]["imu"]
