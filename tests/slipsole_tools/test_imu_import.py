"""import_imu: foot-IMU CSV recordings -> bags (units, frames, REP 145, stamps, bad input)."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from slipsole_bags.bagio import BagReader
from slipsole_detector.detector import DetectorConfig, SoleGeometry
from slipsole_tools import gait_load as GL
from slipsole_tools import imu_import as I
from slipsole_tools import real_gait_eval as E
from slipsole_tools.evaluate import evaluate_bag, read_streams

G = 9.80665
RATE = 200.0
FIXTURE = E.fixture_folder()
needs_fixture = pytest.mark.skipif(
    FIXTURE is None,
    reason="no real-gait fixture folder ($SLIPSOLE_REAL_GAIT or ../shared/fixtures/real-gait)",
)


def _walk(strides=4, stand=1.0):
    """A foot that stands, then walks strides of push-off, swing (toes up), heel rocker back
    to flat (rotating about the IMU itself: the accelerometer reads gravity only); pitch
    theta (rad, + = toes down, about y left) is 0 at every foot flat."""
    t = np.arange(0.0, stand + strides * 1.1 + 0.5, 1.0 / RATE)
    wy = np.zeros_like(t)
    swing = (6.0 * 0.25 + 3.0 * 0.12) / 0.4  # the swing undoes push-off and heel rocker
    for k in range(strides):
        a = stand + k * 1.1
        for start, d, amp in ((a, 0.25, 6.0), (a + 0.25, 0.4, -swing), (a + 0.65, 0.12, 3.0)):
            m = (t >= start) & (t < start + d)
            wy[m] += amp * np.sin(np.pi * (t[m] - start) / d)
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (wy[1:] + wy[:-1]) / RATE)])
    acc = np.column_stack([-G * np.sin(theta), np.zeros_like(t), G * np.cos(theta)])
    gyr = np.column_stack([np.zeros_like(t), wy, np.zeros_like(t)])
    return t, acc, gyr, theta


def _write(
    path,
    acc,
    gyr,
    *,
    sensors=("left_sensor",),
    time=None,
    accel_scale=1.0,
    gyro_scale=180.0 / math.pi,
    drop=None,
    bad_cell=None,
):
    """A gaitmap-layout CSV: two header rows (sensor, axis), the first column the index."""
    n = len(acc)
    head0, head1 = ["sensor"], ["axis"]
    cols = []
    for s in sensors:
        for k, ax in enumerate(("acc_x", "acc_y", "acc_z")):
            cols.append((s, ax, acc[:, k] / accel_scale))
        for k, ax in enumerate(("gyr_x", "gyr_y", "gyr_z")):
            cols.append((s, ax, gyr[:, k] * gyro_scale))
    cols = [c for c in cols if c[1] != drop]
    for s, ax, _ in cols:
        head0.append(s)
        head1.append(ax)
    tcol = np.arange(n) if time is None else time
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head0)
        w.writerow(head1)
        for i in range(n):
            row = [repr(float(tcol[i])) if time is not None else str(int(tcol[i]))]
            row += [repr(float(c[2][i])) for c in cols]
            if bad_cell and i == bad_cell[0]:
                row[bad_cell[1]] = "n/a"
            w.writerow(row)
    return path


def _spec(**kw):
    d = {"recording": {"rate_hz": RATE, "sensor": "left_sensor", "stance_source": "imu"}}
    for k, v in kw.items():
        if isinstance(v, dict):
            d.setdefault(k, {}).update(v)
        else:
            d["recording"][k] = v
    return I.spec_from_dict(d)


def _imu(bag):
    streams, problems = read_streams(bag)
    imu = streams["imu"]
    acc = np.column_stack([imu.num(f"linear_acceleration.{a}") for a in "xyz"])
    gyr = np.column_stack([imu.num(f"angular_velocity.{a}") for a in "xyz"])
    q = np.column_stack([imu.num(f"orientation.{a}") for a in "wxyz"])
    return streams, problems, imu.stamp(), acc, gyr, q, imu.num("orientation_covariance")


def test_import_units_frames_and_rep145(tmp_path):
    t, acc, gyr, theta = _walk()
    csv_path = _write(tmp_path / "walk.csv", acc, gyr)  # m/s^2 and deg/s, as gaitmap's
    rep = I.import_recording(csv_path, tmp_path / "bag", _spec())
    assert rep["topics"] == {
        "/clock": len(t),
        "/wall_strain": len(t),
        "/imu": len(t),
        "/tf_static": 1,
    }
    streams, problems, ts, a, w, q, cov = _imu(tmp_path / "bag")
    assert problems == []
    # REP 145: specific force in m/s^2, +g on z at rest; angular rate in rad/s
    assert a[: int(RATE * 0.9)].mean(axis=0) == pytest.approx([0.0, 0.0, G], abs=1e-9)
    assert w[:, 1] == pytest.approx(gyr[:, 1], abs=1e-9)
    assert a == pytest.approx(acc, abs=1e-9)
    # the attitude: a unit quaternion whose pitch follows the foot's (AHRS from the data)
    assert np.linalg.norm(q, axis=1) == pytest.approx(1.0, abs=1e-9)
    pitch, roll = I.quaternion_pitch_roll(q)
    assert np.max(np.abs(pitch - theta)) < math.radians(0.5)
    assert np.max(np.abs(roll)) < 1e-6
    assert np.all(cov[:, 0] > 0) and cov[0, 8] == pytest.approx(math.pi**2 / 3)
    # stamps: start offset + index / rate, increasing, the log time is the header stamp
    assert ts == pytest.approx(1.0 + np.arange(len(t)) / RATE, abs=1e-9)
    assert np.all(np.diff(ts) > 0)
    with BagReader(tmp_path / "bag") as r:
        by_topic = {}
        for m, msg in r.decoded():
            stamp = getattr(msg, "header", None)
            stamp = msg.clock if m.topic == "/clock" else stamp.stamp if stamp else None
            if m.topic in ("/imu", "/clock", "/wall_strain"):
                assert m.stamp_ns == stamp.sec * 10**9 + stamp.nanosec
                by_topic.setdefault(m.topic, []).append(m.stamp_ns)
            if m.topic == "/tf_static":
                tf = msg.transforms[0]
                assert (tf.header.frame_id, tf.child_frame_id) == ("sole_link", "sole_imu_link")
        for topic, st in by_topic.items():
            assert np.all(np.diff(st) > 0), topic
    # frames and gauges
    assert streams["imu"].text("header.frame_id") == "sole_imu_link"
    assert streams["wall_strain"].text("header.frame_id") == "sole_link"
    assert streams["wall_strain"].text("gauge_names") == [f"bladder{i}_axial" for i in range(4)]
    assert (tmp_path / "bag" / "import.json").exists()


def test_the_bag_reads_with_rosbags_too(tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from slipsole_bags.types import slipsole_typesdict

    t, acc, gyr, _ = _walk(strides=2)
    I.import_recording(_write(tmp_path / "w.csv", acc, gyr), tmp_path / "bag", _spec())
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(slipsole_typesdict())
    n = {}
    with Reader(tmp_path / "bag") as r:
        for conn, _ts, raw in r.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            n[conn.topic] = n.get(conn.topic, 0) + 1
            if conn.topic == "/imu" and n[conn.topic] == 1:
                assert msg.linear_acceleration.z == pytest.approx(G)
            if conn.topic == "/wall_strain" and n[conn.topic] == 1:
                assert list(msg.strain) == [0.0] * 4
    assert n["/imu"] == n["/wall_strain"] == n["/clock"] == len(t)


def test_deg_and_rad_and_g_give_the_same_bag_content(tmp_path):
    _t, acc, gyr, _ = _walk(strides=2)
    a = _write(tmp_path / "deg.csv", acc, gyr)
    b = _write(tmp_path / "rad_g.csv", acc, gyr, accel_scale=G, gyro_scale=1.0)
    I.import_recording(a, tmp_path / "a", _spec())
    I.import_recording(b, tmp_path / "b", _spec(accel_unit="g", gyro_unit="rad/s"))
    _, _, _, aa, wa, qa, _ = _imu(tmp_path / "a")
    _, _, _, ab, wb, qb, _ = _imu(tmp_path / "b")
    assert ab == pytest.approx(aa, abs=1e-9) and wb == pytest.approx(wa, abs=1e-9)
    assert qb == pytest.approx(qa, abs=1e-9)


def test_wrong_units_are_refused_naming_them(tmp_path):
    _t, acc, gyr, _ = _walk(strides=2)
    deg = _write(tmp_path / "deg.csv", acc, gyr)
    with pytest.raises(I.RecordingError, match="is the unit deg/s"):
        I.prepare(deg, _spec(gyro_unit="rad/s"))
    with pytest.raises(I.RecordingError, match=r"m/s\^2 or g"):
        I.prepare(deg, _spec(accel_unit="g"))
    moving = acc.copy()
    moving[300:320, 2] += 8.0  # the foot accelerates; the file is in rad/s
    rad = _write(tmp_path / "rad.csv", moving, gyr, gyro_scale=1.0)
    with pytest.raises(I.RecordingError, match="rad/s declared as deg/s"):
        I.prepare(rad, _spec())
    assert I.prepare(rad, _spec(gyro_unit="rad/s")).gyr == pytest.approx(gyr)
    with pytest.raises(I.RecordingError, match="unknown gyro unit 'rpm'"):
        I.prepare(deg, _spec(gyro_unit="rpm"))
    with pytest.raises(I.RecordingError, match="unknown accelerometer unit 'ft/s'"):
        I.prepare(deg, _spec(accel_unit="ft/s"))
    with pytest.raises(I.RecordingError, match="rate is not declared"):
        I.prepare(deg, I.spec_from_dict({"sensor": "left_sensor"}))


def test_malformed_csvs_are_refused_naming_the_column_or_line(tmp_path):
    t, acc, gyr, _ = _walk(strides=1)
    with pytest.raises(I.RecordingError, match="no column 'acc_z' for sensor 'left_sensor'"):
        I.prepare(_write(tmp_path / "a.csv", acc, gyr, drop="acc_z"), _spec())
    with pytest.raises(I.RecordingError, match=r"line 13, column 'gyr_y': 'n/a'"):
        I.prepare(_write(tmp_path / "b.csv", acc, gyr, bad_cell=(10, 5)), _spec())
    two = _write(tmp_path / "c.csv", acc, gyr, sensors=("left_sensor", "right_sensor"))
    with pytest.raises(I.RecordingError, match=r"no sensor 'middle_sensor'.*left_sensor"):
        I.prepare(two, _spec(sensor="middle_sensor"))
    with pytest.raises(I.RecordingError, match="declare which one"):
        I.prepare(two, I.spec_from_dict({"rate_hz": RATE}))
    back = np.arange(len(t), dtype=float)
    back[20] = 5.0
    with pytest.raises(I.RecordingError, match=r"does not increase at line 23 \(19.0 -> 5.0\)"):
        I.prepare(_write(tmp_path / "d.csv", acc, gyr, time=back), _spec())
    secs = np.arange(len(t)) / 100.0  # seconds at 100 Hz, but 200 Hz declared
    with pytest.raises(I.RecordingError, match="neither one sample nor 1/rate"):
        I.prepare(_write(tmp_path / "e.csv", acc, gyr, time=secs), _spec())
    ragged = tmp_path / "f.csv"
    lines = (tmp_path / "b.csv").read_text().splitlines()
    ragged.write_text("\n".join(lines[:5] + [lines[5] + ",1.0"] + lines[6:]) + "\n")
    with pytest.raises(I.RecordingError, match="line 6 has"):
        I.prepare(ragged, _spec())
    empty = tmp_path / "g.csv"
    empty.write_text("sensor,left_sensor\naxis,acc_x\n")
    with pytest.raises(I.RecordingError, match="no data rows"):
        I.prepare(empty, _spec())
    with pytest.raises(I.RecordingError, match="unknown keys mounting"):
        I.spec_from_dict({"mounting": {"lever": [0, 0, 0]}})
    with pytest.raises(I.RecordingError, match="lever_arm must be three finite numbers"):
        I.prepare(two, _spec(mounting={"lever_arm": [0.1, 0.0]}))


def test_time_in_seconds_is_read_and_checked_against_the_rate(tmp_path):
    t, acc, gyr, _ = _walk(strides=1)
    p = I.prepare(_write(tmp_path / "s.csv", acc, gyr, time=np.arange(len(t)) / RATE), _spec())
    assert p.report["time_unit"] == "s"
    assert p.t == pytest.approx(1.0 + np.arange(len(t)) / RATE)


def test_mounting_rotation_levelling_and_upside_down(tmp_path):
    _t, acc, gyr, _ = _walk(strides=2)
    # a sensor mounted pitched 30 deg toes-down and rolled 10 deg on the shoe
    R = I.rpy_matrix((10.0, 30.0, 0.0))  # sensor axes in the sole frame
    tilted = _write(tmp_path / "tilt.csv", acc @ R, gyr @ R)  # v_sensor = R^T v_sole
    p = I.prepare(tilted, _spec(mounting={"rotation_rpy_deg": [10.0, 30.0, 0.0]}))
    assert p.acc == pytest.approx(acc, abs=1e-9) and p.gyr == pytest.approx(gyr, abs=1e-9)
    p = I.prepare(tilted, _spec(mounting={"level": "start"}))  # the first second is at rest
    assert p.acc[:100].mean(axis=0) == pytest.approx([0.0, 0.0, G], abs=1e-6)
    assert p.gyr[:, 1] == pytest.approx(gyr[:, 1], abs=1e-6)  # yaw is not observable: none
    q = I.prepare(tilted, _spec(mounting={"level": "foot_flat"}))
    assert q.report["rest_tilt_deg"] < 0.01
    with pytest.raises(I.RecordingError, match="not at rest"):
        I.prepare(tilted, _spec(mounting={"level": "start", "level_window_s": [1.0, 2.0]}))
    flip = I.rpy_matrix((180.0, 0.0, 0.0))
    upside = _write(tmp_path / "up.csv", acc @ flip, gyr @ flip)
    with pytest.raises(I.RecordingError, match="upside down"):
        I.prepare(upside, _spec())
    p = I.prepare(upside, _spec(mounting={"rotation_rpy_deg": [180.0, 0.0, 0.0]}))
    assert p.acc[:100, 2].mean() == pytest.approx(G)


def test_relocating_the_imu_adds_the_rigid_body_terms(tmp_path):
    t, acc, gyr, _ = _walk(strides=2)
    r = np.array([0.0, 0.0, -0.06])  # to a point 6 cm below the IMU
    a = I.relocate(t, acc, gyr, r)
    alpha = I.angular_acceleration(t, gyr)
    # about y only: f' = f + alpha_y (r_z, 0, -r_x) - w_y^2 (r_x, 0, r_z)
    i = int(np.argmax(np.abs(alpha[:, 1])))
    assert a[i, 0] - acc[i, 0] == pytest.approx(alpha[i, 1] * r[2], rel=1e-9)
    assert a[i, 2] - acc[i, 2] == pytest.approx(-(gyr[i, 1] ** 2) * r[2], rel=1e-9)
    p = I.prepare(
        _write(tmp_path / "w.csv", acc, gyr),
        _spec(mounting={"lever_arm": [0.1, 0.0, 0.07], "relocate": [0.1, 0.0, 0.01]}),
    )
    assert p.acc == pytest.approx(a, abs=1e-9)
    assert p.report["imu_position_in_sole_link"] == [0.1, 0.0, 0.01]


def test_no_orientation_sets_covariance_minus_one(tmp_path):
    _t, acc, gyr, _ = _walk(strides=1)
    I.import_recording(
        _write(tmp_path / "w.csv", acc, gyr),
        tmp_path / "bag",
        _spec(orientation={"source": "none"}),
    )
    _, _, _, _, _, q, cov = _imu(tmp_path / "bag")
    assert np.all(cov[:, 0] == -1.0)
    assert q[:, 0] == pytest.approx(1.0)  # identity, not used


def test_resampling_to_1khz(tmp_path):
    t, acc, gyr, _ = _walk(strides=1)
    p = I.prepare(_write(tmp_path / "w.csv", acc, gyr), _spec(resample_hz=1000.0))
    assert np.diff(p.t) == pytest.approx(1e-3)
    assert p.gyr[:, 1] == pytest.approx(np.interp(p.t, 1.0 + t, gyr[:, 1]))


def test_the_cli_and_the_sidecar(tmp_path, capsys):
    _t, acc, gyr, _ = _walk(strides=2)
    csv_path = _write(tmp_path / "walk.csv", acc, gyr)
    (tmp_path / "walk.yaml").write_text(
        "recording:\n  rate_hz: 200\n  sensor: left_sensor\n  gyro_unit: deg/s\n"
        "mounting:\n  lever_arm: [0.08, 0.0, 0.07]\nload:\n  body_mass: 80\n"
    )
    assert I.main([str(csv_path), "-o", str(tmp_path / "bag")]) == 0
    rep = __import__("json").loads((tmp_path / "bag" / "import.json").read_text())
    assert rep["spec"]["load"]["body_mass"] == 80 and rep["recording"]["stance_source"] == "imu"
    assert rep["recording"]["imu_position_in_sole_link"] == [0.08, 0.0, 0.07]
    assert I.main([str(csv_path), "-o", str(tmp_path / "bag2"), "--gyro-unit", "rad/s"]) == 2
    assert "is the unit deg/s" in capsys.readouterr().err
    assert I.main([str(csv_path), "-o", str(tmp_path / "bag")]) == 2  # exists already
    assert "exists already" in capsys.readouterr().err


def test_evaluate_replays_an_imported_bag(tmp_path):
    """`evaluate BAG` (the cores without DDS) runs on an imported bag and sees the stances."""
    t, acc, gyr, _ = _walk(strides=4)
    I.import_recording(_write(tmp_path / "w.csv", acc, gyr), tmp_path / "bag", _spec())
    rep = evaluate_bag(tmp_path / "bag", tmp_path / "ev", mass=70.0)
    assert rep["refused"] == {"detector": 0, "controller": 0} and rep["problems"] == []
    assert rep["samples"]["imu"] == rep["samples"]["wall_strain"] == len(t)
    assert (tmp_path / "ev" / "evaluation.json").exists()
    # The synthetic foot rotates about the IMU, which never moves. Replaced assertion (issue 9):
    # the old detector integrated the IMU's velocity and saw nothing; the redesign estimates the
    # contact point's velocity, and with its default geometry (heel and forefoot pivots away
    # from the IMU) a foot turning while the IMU stays put means a sliding contact point.
    assert rep["detection_time_s"] is not None
    # told that the foot turns about the IMU itself (every pivot there), nothing to declare
    at_imu = SoleGeometry(imu_x=0.1, imu_z=0.0, heel_x=0.1, forefoot_x=0.1, forefoot_z=0.0)
    rep = evaluate_bag(
        tmp_path / "bag", None, detector=DetectorConfig(body_mass=70.0, geometry=at_imu)
    )
    assert rep["detection_time_s"] is None and not rep["actuated"]


@needs_fixture
def test_evaluate_with_the_ground_wrench_on_a_real_recording(tmp_path):
    """FrictionImpulseMonitor estimated the weight as the median normal force of the 0.3 s
    before an actuation, swing samples (F = 0) included: on a real recording the median was 0
    and the report failed ('weight: must be > 0'). It now takes the loaded samples only."""
    rec = E.CATALOGUE[0]
    I.import_recording(
        FIXTURE / rec.file, tmp_path / "bag", E.recording_spec(rec, FIXTURE), ground_wrench=True
    )
    rep = evaluate_bag(tmp_path / "bag", None, mass=70.0, figure=False)
    opens = [c for c in rep["valve_commands"] if c["open"]]
    assert len(rep["impulse_reports"]) == len(opens)
    for r in rep["impulse_reports"]:  # one per valve firing, each with a stance weight
        assert r["weight"] > 0.3 * 70.0 * 9.80665


def test_the_attitude_is_converged_from_the_first_sample_of_a_recording_started_mid_walk():
    """A recording that starts mid-swing (the foot 45 deg toes down and accelerating forward
    at up to 6 m/s^2): started from the first 50 ms' gravity reading the AHRS is 34 deg off
    there and still 4.5 deg at the first foot flat; the converged start (the first 10 s run
    forward and back first) is within 2 deg at the first sample and 0.4 deg at the first
    foot flat, as a sole's filter running since power-on would be."""
    t, acc, gyr, theta = _walk(strides=6, stand=1.0)
    acc = acc.copy()
    for k in range(6):  # the swing's forward acceleration: |f| is not g there
        a = 1.0 + k * 1.1 + 0.25
        m = (t >= a) & (t < a + 0.4)
        acc[m, 0] += 6.0 * np.sin(np.pi * (t[m] - a) / 0.4)
    i0 = round((1.0 + 0.25 + 0.1) * RATE)  # start 0.1 s into the first swing
    t, acc, gyr, theta = t[i0:], acc[i0:], gyr[i0:], theta[i0:]
    assert math.degrees(theta[0]) > 40.0
    flat = (t >= 1.0 + 0.77 + 0.02) & (t < 1.0 + 1.1)  # the first foot flat
    err = {}
    for init in ("gravity", "converged"):
        pitch, _ = I.quaternion_pitch_roll(I.ahrs_quaternions(t, acc, gyr, initial=init))
        e = np.degrees(np.abs(pitch - theta))
        err[init] = (e[:20].max(), float(np.median(e[flat])))
    assert err["gravity"][0] > 20.0 and err["gravity"][1] > 3.0
    assert err["converged"][0] < 3.0 and err["converged"][1] < 0.6
    with pytest.raises(I.RecordingError, match="orientation.initial"):
        I.validate_spec(_spec(orientation={"initial": "last"}))


@needs_fixture
def test_the_ms_walks_attitude_is_converged_at_its_first_foot_flat():
    """The MS walk's right sensor starts mid-walk: from the first 50 ms' gravity the AHRS
    pitch was 27, 16, 9 and 4 deg off the accelerometer's tilt at its first four foot flats;
    converged it is 1.6-1.8 deg off, what the filter is at this sensor's ~0.1 s foot flats
    throughout the recording (median +1.8 deg)."""
    rec = next(r for r in E.CATALOGUE if r.name == "ms_right")

    def first_flats(initial):
        spec = E.recording_spec(rec, FIXTURE, {"orientation": {"initial": initial}})
        p = I.prepare(FIXTURE / rec.file, spec)
        pitch, _ = I.quaternion_pitch_roll(p.quat)
        tilt = np.arctan2(-p.acc[:, 0], np.hypot(p.acc[:, 1], p.acc[:, 2]))
        out = []
        for s in p.stances[:4]:
            m = (p.t >= s.foot_flat) & (p.t <= s.heel_off)
            out.append(math.degrees(float(np.median(pitch[m] - tilt[m]))))
        return np.array(out), p.report["ahrs_pitch_error_at_rest_deg"]["median"]

    before, _ = first_flats("gravity")
    after, median = first_flats("converged")
    assert before[0] > 20.0 and before[1] > 10.0
    assert np.all(np.abs(after) < 2.5)
    assert abs(after[0] - median) < 0.5  # as converged as anywhere later in the recording


def _slice(src: Path, dst: Path, n: int) -> Path:
    with open(src) as fh:
        lines = [next(fh) for _ in range(n + 2)]
    dst.write_text("".join(lines))
    return dst


@needs_fixture
def test_a_real_slice_units_and_frames(tmp_path):
    """The first 1400 samples (6.8 s, standing then five left strides) of imu_sample.csv."""
    csv_path = _slice(FIXTURE / "imu_sample.csv", tmp_path / "slice.csv", 1400)
    rec = E.CATALOGUE[0]
    spec = E.recording_spec(rec, FIXTURE)
    rep = I.import_recording(csv_path, tmp_path / "bag", spec)
    r = rep["recording"]
    # gaitmap: m/s^2 with gravity, deg/s: at rest |f| = g within 1 %; swing rates ~5-11 rad/s
    assert r["unit_check"]["specific_force_at_rest_mps2"] == pytest.approx(G, rel=0.01)
    assert 5.0 < r["unit_check"]["max_rate_rad_s"] < 15.0
    # the shoe sensor is rolled ~15 deg and pitched ~4 deg toes-up; levelled at foot flat
    gx, gy, gz = r["rest_gravity_before_levelling"]
    assert 12.0 < math.degrees(math.atan2(gy, gz)) < 19.0 and gx > 0
    assert r["rest_tilt_deg"] < 1.0
    # the labelled stances inside the slice, and the IMU detection agrees with them
    ev = r["events"]
    assert ev["stances"] == 28 and ev["outside_recording"] == 28 - len(rep["stances"])
    assert len(rep["stances"]) >= 3
    agree = ev["imu_detection_vs_events"]
    assert agree["matched"] == len(rep["stances"])
    assert abs(agree["ic_error"]["mean_ms"]) < 10 and abs(agree["tc_error"]["mean_ms"]) < 15
    # the swing pitches the toes up: y is to the left (negative rate in swing)
    _streams, problems, ts, _a, w, _q, _cov = _imu(tmp_path / "bag")
    st = rep["stances"]
    swing = (ts > st[0]["tc"]) & (ts < st[1]["ic"])
    assert np.trapezoid(w[swing, 1], ts[swing]) < -1.0  # more than 57 deg toes-up
    assert problems == []


def test_fast_layout_matches_rosbags_encoding():
    """The patched CDR template decodes to the values put in (every slot, the stamp)."""
    from slipsole_bags.types import TypeRegistry

    reg = TypeRegistry()
    S = reg.store.types
    Hdr, T0 = S["std_msgs/msg/Header"], S["builtin_interfaces/msg/Time"](0, 0)
    lay = I._FixedLayout(
        reg,
        "slipsole_msgs/msg/WallStrain",
        lambda *v: S["slipsole_msgs/msg/WallStrain"](
            Hdr(T0, "sole_link"), np.array(v), GL.gauge_names(4)
        ),
        4,
    )
    vals = np.array([[-0.1, -0.2, -0.3, -0.4], [0.0, -1e-3, 2e-3, -0.5]])
    rows = lay.fill(np.array([1_500_000_000, 2_000_000_001]), list(vals.T))
    for k in range(2):
        m = reg.decode("slipsole_msgs/msg/WallStrain", rows[k].tobytes())
        assert list(m.strain) == vals[k].tolist() and m.gauge_names == GL.gauge_names(4)
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == [(1, 500_000_000), (2, 1)][k]
