"""The campaign runner: seeds per task, Parquet chunks + manifest, resume, bad input.

The cluster tests share one LocalCluster (2 workers, 1 thread each) and reach it through
``scheduler=`` (the ``--scheduler`` path); one test goes through the default path that
starts its own LocalCluster. The reference for "bit-for-bit" is the same tasks run in this
process in task order: a cluster result equal to it does not depend on the worker count or
the completion order.
"""

import itertools
import json
import math

import numpy as np
import pyarrow as pa
import pytest

from slipsole_tools import campaign as C
from slipsole_tools import campaign_tasks as CT

SPEC = {"n_slips": 2, "n_normal": 2}


def _columns(table) -> dict:
    """Each column as bytes (floats bit-for-bit, NaN included) or as a list (strings)."""
    out = {}
    for name in table.column_names:
        col = table.column(name).to_numpy(zero_copy_only=False)
        out[name] = col.tobytes() if col.dtype.kind in "fiub" else list(col)
    return out


def _reference(kind, spec, seed=0):
    rows = CT.run_chunk(kind, CT.KINDS[kind]["tasks"](spec, seed))
    return pa.Table.from_pylist(rows, schema=C._arrow_schema(CT.KINDS[kind]["columns"]))


@pytest.fixture(scope="module")
def reference():
    return _reference("detector", SPEC)


@pytest.fixture(scope="module")
def scheduler():
    from dask.distributed import LocalCluster

    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


# ---------------------------------------------------------------------- no cluster
def test_task_seeds_follow_the_task_not_its_neighbours(reference):
    tasks = CT.detector_tasks(SPEC, 0)
    assert [t["seed_key"] for t in tasks] == [0, 1, 2, 3]
    assert [t["label"] for t in tasks] == ["slip", "slip", "normal", "normal"]
    # the last task alone, run first, gives the row it gives after the others
    alone = CT.run_chunk("detector", [tasks[3]])
    schema = C._arrow_schema(CT.DETECTOR_COLUMNS)
    assert _columns(pa.Table.from_pylist(alone, schema=schema)) == _columns(reference.slice(3))
    # another seed draws other steps
    other = CT.run_chunk("detector", CT.detector_tasks({"n_slips": 1, "n_normal": 0}, 1))
    assert other[0]["mu_k"] != reference.column("mu_k")[0].as_py()


def test_detector_rows_score_the_steps(reference):
    rows = reference.to_pylist()
    slips, normals = rows[:2], rows[2:]
    # the seed-0 contaminated-floor steps are dangerous slips the detector declares and the
    # controller fires on, after the onset; the dry-floor steps are not slips
    for r in slips:
        assert r["truth_slip"] and r["declared"] and r["fired"]
        # after the onset; the redesigned detector fires when the slide is projected to become
        # dangerous, 79 ms median / 99 ms p95 on the flat foot and later on the rolling foot
        # (docs/detector.md: the latency bar of issue 9 is not met)
        assert 0.0 < r["latency_s"] < 0.2
        assert r["t_fired_s"] >= r["t_declared_s"]
        assert r["peak_speed_mps"] > 0.5
    for r in normals:
        assert not r["truth_slip"]
        assert math.isnan(r["onset_s"])
        assert r["mu_k"] >= 0.35


def test_unknown_kind_and_fields_are_clear_errors(tmp_path, capsys):
    with pytest.raises(
        CT.SpecError, match="unknown campaign kind 'nope'.*detector, calibration, design"
    ):
        C.run("nope", tmp_path / "a")
    with pytest.raises(CT.SpecError, match="unknown field.*n_slip\\b"):
        C.run("detector", tmp_path / "b", spec={"n_slip": 3})
    with pytest.raises(CT.SpecError, match="n_normal must be a non-negative integer"):
        CT.detector_tasks({"n_normal": -1}, 0)
    with pytest.raises(CT.SpecError, match="flow_multipliers holds 'x'"):
        CT.design_tasks({"flow_multipliers": [1, "x"]}, 0)
    assert C.main(["nope", "--out", str(tmp_path / "c")]) == 2
    assert "unknown campaign kind 'nope'" in capsys.readouterr().err
    assert C.main(["detector", "--out", str(tmp_path / "d"), "--set", "n_slips"]) == 2
    assert "--set takes KEY=VALUE" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "c").exists()


def test_a_folder_of_another_campaign_or_a_broken_manifest_is_refused(tmp_path):
    out = tmp_path / "camp"
    (out / "chunks").mkdir(parents=True)
    ident = {"kind": "detector", "seed": 0, "spec": {"n_slips": 0, "n_normal": 0}}
    m = {"format": C.FORMAT, **ident, "chunk_size": 10, "n_tasks": 0, "chunks": {}}
    (out / C.MANIFEST).write_text(json.dumps(m))
    done = C.run("detector", out, 0, {"n_slips": 0, "n_normal": 0}, progress=False)
    assert done["complete"] and done["chunks"] == {}  # nothing to run, no cluster needed
    with pytest.raises(C.CampaignError, match="holds another campaign"):
        C.run("detector", out, 1, {"n_slips": 0, "n_normal": 0})
    (out / C.MANIFEST).write_text("{not json")
    with pytest.raises(C.CampaignError, match="unreadable manifest"):
        C.run("detector", out, 0, {"n_slips": 0, "n_normal": 0})


def test_design_task_runs_one_slip_disarmed_and_armed():
    tasks = CT.design_tasks({"n_slips": 1, "flow_multipliers": [10.0], "latencies_s": [0.02]}, 0)
    assert len(tasks) == 1 and tasks[0]["bladder_height_m"] > 0
    rows = CT.run_chunk("design", tasks)
    assert len(rows) == 1
    r = rows[0]
    assert r["disarmed_dangerous"] and r["fired"]
    assert r["disarmed_peak_speed_mps"] > 0.5
    # the design sole is the demo's, on its physical floor (vegetable oil on vinyl, treaded heel;
    # docs/friction.md): there the collapse does not shorten the slide (film_answer measured
    # +0.9 cm at 10x); the valves act (the slip changes), and it stays dangerous
    assert r["armed_dangerous"]
    assert r["armed_peak_speed_mps"] != pytest.approx(r["disarmed_peak_speed_mps"], abs=1e-3)
    assert r["armed_slide_m"] >= r["disarmed_slide_m"] - 0.005


# ---------------------------------------------------------------------- on a LocalCluster
@pytest.mark.system
@pytest.mark.slow
def test_interrupted_and_resumed_equals_one_uninterrupted_run(tmp_path, scheduler, reference):
    out = tmp_path / "camp"
    lines = []
    m = C.run(
        "detector", out, 0, SPEC, chunk=1, scheduler=scheduler, max_chunks=2, log=lines.append
    )
    assert not m["complete"] and len(m["chunks"]) == 2
    assert any("stopped after 2 chunks" in s for s in lines)
    first = set(m["chunks"])
    m = C.run("detector", out, 0, SPEC, chunk=1, scheduler=scheduler)
    assert m["complete"] and len(m["chunks"]) == 4
    assert {k: v["sha256"] for k, v in m["chunks"].items() if k in first} == {
        k: C._sha256(out / "chunks" / m["chunks"][k]["file"]) for k in first
    }
    got = C.read_results(out)
    assert got.num_rows == 4
    assert _columns(got) == _columns(reference)

    # a corrupt chunk on resume: reported and re-run, nothing lost
    bad = out / "chunks" / m["chunks"]["00001"]["file"]
    bad.write_bytes(b"PAR1 not a parquet file")
    lines.clear()
    m = C.run("detector", out, 0, SPEC, chunk=1, scheduler=scheduler, log=lines.append)
    assert any("chunk 00001" in s and "SHA-256" in s for s in lines)
    assert m["complete"]
    assert _columns(C.read_results(out)) == _columns(reference)
    # a missing one too
    (out / "chunks" / m["chunks"]["00002"]["file"]).unlink()
    lines.clear()
    C.run("detector", out, 0, SPEC, chunk=1, scheduler=scheduler, log=lines.append)
    assert any("chunk 00002" in s and "missing" in s for s in lines)
    assert _columns(C.read_results(out)) == _columns(reference)


@pytest.mark.system
@pytest.mark.slow
def test_the_command_on_its_own_local_cluster(tmp_path, reference, capsys):
    out = tmp_path / "camp"
    args = ["detector", "--out", str(out), "--set", "n_slips=2", "--set", "n_normal=2"]
    assert C.main([*args, "--chunk", "3", "--workers", "1"]) == 0
    cap = capsys.readouterr()
    assert "4/4 tasks (100 %)" in cap.err and "ETA" in cap.err
    assert "2 chunks, 4 rows" in cap.out and "complete" in cap.out
    summary = json.loads((out / "detector.json").read_text())
    assert summary["slips"] == 2 and summary["declared"] == 2 and summary["normal_steps"] == 2
    assert _columns(C.read_results(out)) == _columns(reference)
    # a second run finds everything done and starts no cluster
    assert C.main([*args, "--chunk", "3"]) == 0
    assert "all 4 tasks already in" in capsys.readouterr().err
    files = sorted(p.name for p in (out / "chunks").iterdir())
    assert files == ["chunk-00000.parquet", "chunk-00001.parquet"]
    m = json.loads((out / C.MANIFEST).read_text())
    assert m["n_tasks"] == 4 and m["columns"]["latency_s"] == "float64"


def test_a_failing_task_names_its_chunk(tmp_path, monkeypatch):
    """A task that raises stops the campaign with the chunk and tasks named; the chunks done
    before stay in the manifest (run in-process through a stand-in client)."""

    def boom(task):
        if task["task"] == 1:
            raise ValueError("bad step")
        zero = {"int64": 0, "float64": 0.0, "bool": False, "string": "slip"}
        return [{k: zero[t] for k, t in CT.DETECTOR_COLUMNS.items()} | {"task": task["task"]}]

    monkeypatch.setitem(CT.KINDS["detector"], "run", boom)

    class Future:
        def __init__(self, fn, args):
            self.fn, self.args = fn, args

        def result(self):
            return self.fn(*self.args)

        def cancel(self):
            pass

    class Client:
        def submit(self, fn, *args, key=None, pure=None):
            return Future(fn, args)

        def close(self):
            pass

    monkeypatch.setattr(C, "_client", lambda workers, scheduler: (Client(), None))
    monkeypatch.setattr(C, "_wait_some", lambda pending: list(pending))
    out = tmp_path / "camp"
    with pytest.raises(C.CampaignError, match=r"chunk 1 \(tasks 1\.\.1\) failed: ValueError"):
        C.run("detector", out, 0, {"n_slips": 3, "n_normal": 0}, chunk=1, progress=False)
    m = json.loads((out / C.MANIFEST).read_text())
    assert list(m["chunks"]) == ["00000"] and not m["complete"]
    assert np.isfinite(m["chunks"]["00000"]["worker_seconds"])
    assert m["chunks"]["00000"]["worker_cpu_seconds"] >= 0.0


def test_design_envelope_counts_dangerous_slips_made_safe(tmp_path):
    from slipsole_tools import campaign_design as D

    assert D.wilson(1, 2) == pytest.approx((0.0945, 0.9055), abs=1e-4)
    assert all(math.isnan(x) for x in D.wilson(0, 0))
    rows = []
    # 3 slips (2 dangerous disarmed) x 2 flows x 2 latencies; slip 0 is made safe by flow 10
    # at either latency, slip 1 by flow 10 at 20 ms only, slip 2 was never dangerous
    for slip, flow, lat in itertools.product(range(3), (1.0, 10.0), (0.02, 0.06)):
        safe = flow == 10.0 and (slip == 0 or lat == 0.02)
        rows.append(
            {
                "slip": slip,
                "flow_multiplier": flow,
                "latency_s": lat,
                "body_mass_kg": 70.0,
                "bladder_height_m": 0.01,
                "truth_slip": True,
                "disarmed_dangerous": slip < 2,
                "armed_dangerous": slip < 2 and not safe,
            }
        )
    s = D.summarise(pa.Table.from_pylist(rows))
    assert s["population"] == {
        "70 kg, 10 mm": {"slips": 3, "truth_slips": 3, "dangerous_disarmed": 2}
    }
    grid = s["pairs"]["flow_multiplier x latency_s"]["cells"]
    assert [[c["made_safe"] for c in row] for row in grid] == [[0, 0], [2, 1]]
    assert grid[1][1]["fraction_safe"] == 0.5 and grid[1][1]["dangerous"] == 2
    assert s["smallest_flow_for_90pct_per_latency"] == {"20 ms": 10.0, "60 ms": None}
    written = D.report(tmp_path, pa.Table.from_pylist(rows))
    assert [p.name for p in written] == [
        "design.json",
        "envelope_flow_multiplier_x_latency_s.png",
    ]
    assert json.loads(written[0].read_text())["levels"]["latency_s"] == [0.02, 0.06]


# ---------------------------------------------------------------------------- calibration kind
def test_calibration_tasks_are_the_benchmark_grid_with_seeds_per_task():
    spec = {"cases": ["none:drop_test", "sensor_delay:horizontal_force"], "seeds": 2}
    spec["noise_scales"] = [0.5, 2.0]
    tasks = CT.calibration_tasks(spec, seed=3)
    assert len(tasks) == 2 * 2 * 2
    assert [t["task"] for t in tasks] == list(range(8))
    assert {t["seed"] for t in tasks} == {3000, 3001}  # seed * 1000 + k, on any worker
    assert tasks[0] == {"task": 0, "case": "none:drop_test", "noise_scale": 0.5, "seed": 3000}
    # every case of calibrate_bench by default: 17 cases x 3 noise scales x 3 seeds
    assert len(CT.calibration_tasks({}, 0)) == 17 * 3 * 3
    with pytest.raises(CT.SpecError, match="unknown case.*nothing:drop_test.*expected some of"):
        CT.calibration_tasks({"cases": ["nothing:drop_test"]}, 0)
    with pytest.raises(CT.SpecError, match="noise_scales holds 0.0; each must be > 0.0"):
        CT.calibration_tasks({"noise_scales": [0.0]}, 0)


@pytest.mark.slow
def test_a_calibration_task_is_the_benchmark_run_and_the_summary_counts_it(monkeypatch):
    from slipsole_tools import calibrate_bench as CB

    (task,) = CT.calibration_tasks(
        {"cases": ["sensor_delay:horizontal_force"], "seeds": 1, "noise_scales": [1.0]}, 0
    )
    # the task runs the benchmark's own run (bench_row) with one fitting process: seen here
    calls = []
    real = CB.bench_row

    def spy(*args, **kwargs):
        calls.append((args, kwargs))
        out = real(*args, **kwargs)
        calls[-1] += (out,)
        return out

    monkeypatch.setattr(CB, "bench_row", spy)
    (row,) = CT.run_chunk("calibration", [task])
    ((args, kwargs, bench),) = calls
    case = next(c for c in CB.CASES if CB.case_id(c[0], c[1], c[3]) == task["case"])
    assert args == (*case, 0, 1.0) and kwargs == {"workers": 1}
    assert row["verdict"] == bench["verdict"] == "explained"
    assert row["named"] == bench["named"] == "sensor_delay" and row["named_right"]
    assert row["parameter_error_max"] == max(bench["parameter_error"].values()) <= 0.05
    assert row["seconds"] == bench["seconds"] and row["rig"] == "horizontal_force"
    table = pa.Table.from_pylist([row], schema=C._arrow_schema(CT.CALIBRATION_COLUMNS))
    s = C.calibration_summary(table)
    assert s["confusion"] == {"sensor_delay": {"sensor_delay": 1}}
    assert s["identification"]["named_right"] == 1 and s["parameters_within_5pct"]["within"] == 1
