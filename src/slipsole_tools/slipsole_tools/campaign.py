"""`campaign`: population campaigns on dask.distributed, streamed to Parquet, resumable.

One runner whatever the cluster: a ``LocalCluster`` on this machine by default (``--workers
N``, one thread each), or ``--scheduler ADDRESS`` for a cluster started elsewhere
(docs/campaigns.md); the tasks, chunks, files and resume are the same either way.

A campaign is a kind (``slipsole_tools.campaign_tasks.KINDS``: ``detector``, ``calibration``,
``design``), a
seed and a spec. The kind's generator turns them into tasks, each with its own seed
(``SeedSequence(seed, spawn_key=(key, stream))``), so the rows never depend on the worker
count or the completion order. Tasks go out in chunks of ``--chunk`` tasks; each finished
chunk is written to ``<out>/chunks/chunk-NNNNN.parquet`` (written to a temporary name, then
renamed) and recorded, with its SHA-256, in ``<out>/manifest.json``. A re-run with the same
``--out`` (same kind, seed, spec and chunk size) runs only the chunks the manifest does not
hold a good file for: a missing or corrupt chunk file is reported on stderr and re-run.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import logging
import math
import os
import sys
import time
from pathlib import Path

import yaml

from . import campaign_tasks as CT

FORMAT = "slipsole-campaign/1"
MANIFEST = "manifest.json"


class CampaignError(RuntimeError):
    """The output folder or the cluster cannot run this campaign as asked."""


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _arrow_schema(columns: dict):
    import pyarrow as pa

    types = {
        "int64": pa.int64(),
        "float64": pa.float64(),
        "bool": pa.bool_(),
        "string": pa.string(),
    }
    return pa.schema([(name, types[t]) for name, t in columns.items()])


def _write_chunk(path: Path, rows: list[dict], columns: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    missing = [c for c in columns if rows and c not in rows[0]]
    if missing:
        raise CampaignError(f"{path.name}: the task rows lack the column(s) {missing}")
    table = pa.Table.from_pylist(rows, schema=_arrow_schema(columns))
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    _atomic_write(path, sink.getvalue().to_pybytes())


def _chunk_name(i: int) -> str:
    return f"chunk-{i:05d}.parquet"


class Progress:
    """One progress line on stderr: done/total tasks, rate, ETA (a fresh line per update when
    stderr is not a terminal)."""

    def __init__(self, name: str, total: int, done: int, stream=None, enabled=True):
        self.name, self.total, self.done0, self.done = name, total, done, done
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def update(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        dt = time.perf_counter() - self.t0
        rate = (self.done - self.done0) / dt if dt > 0 else math.nan
        left = self.total - self.done
        eta = left / rate if rate and rate > 0 else math.nan
        pct = 100.0 * self.done / self.total if self.total else 100.0
        line = (
            f"campaign {self.name}: {self.done}/{self.total} tasks ({pct:.0f} %), "
            f"{rate:.2f} tasks/s, ETA {eta:.0f} s"
        )
        self.stream.write(("\r" + line) if self.tty else line + "\n")
        if self.tty and left == 0:
            self.stream.write("\n")
        self.stream.flush()


def _load_manifest(out: Path) -> dict | None:
    p = out / MANIFEST
    if not p.exists():
        return None
    try:
        m = json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise CampaignError(
            f"{p}: unreadable manifest ({e}); move the folder away or use another --out"
        ) from None
    if not isinstance(m, dict) or m.get("format") != FORMAT:
        raise CampaignError(f"{p}: not a {FORMAT} manifest; use another --out")
    return m


def _good_chunks(out: Path, manifest: dict, log) -> dict:
    """The manifest's chunks whose file is there and has the recorded SHA-256."""
    good = {}
    for key, c in manifest.get("chunks", {}).items():
        f = out / "chunks" / c["file"]
        if not f.exists():
            log(f"campaign: chunk {key}: {f} is missing; re-running its {c['n_tasks']} tasks")
            continue
        if _sha256(f) != c["sha256"]:
            log(
                f"campaign: chunk {key}: {f} does not match the manifest's SHA-256 (corrupt "
                f"or changed); re-running its {c['n_tasks']} tasks"
            )
            continue
        good[key] = c
    return good


def _client(workers: int, scheduler: str | None):
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except OSError as e:
            raise CampaignError(f"no dask scheduler at {scheduler}: {e}") from None
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise CampaignError(f"--workers must be a positive integer, got {workers!r}")
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.WARNING,
    )
    return Client(cluster), cluster


def run(
    kind: str,
    out,
    seed: int = 0,
    spec: dict | None = None,
    *,
    chunk: int = 10,
    workers: int = 2,
    scheduler: str | None = None,
    max_chunks: int | None = None,
    progress: bool = True,
    log=None,
) -> dict:
    """Run (or resume) a campaign into ``out``; returns the manifest.

    ``max_chunks``: stop after that many chunks are written this call (an interruption the
    tests and a cautious user can make on purpose; a re-run resumes).
    """
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    k = CT.kind(kind)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CT.SpecError(f"seed must be a non-negative integer, got {seed!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise CT.SpecError(f"chunk must be a positive integer, got {chunk!r}")
    spec = dict(spec or {})
    tasks = k["tasks"](spec, seed)
    out = Path(out)
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    ident = {"kind": kind, "seed": seed, "spec": spec, "chunk_size": chunk, "n_tasks": len(tasks)}
    manifest = _load_manifest(out)
    if manifest is not None:
        theirs = {key: manifest.get(key) for key in ident}
        if json.dumps(theirs, sort_keys=True) != json.dumps(ident, sort_keys=True):
            raise CampaignError(
                f"{out} holds another campaign ({json.dumps(theirs, sort_keys=True)}), not "
                f"{json.dumps(ident, sort_keys=True)}; use another --out to start a new one"
            )
        manifest["chunks"] = _good_chunks(out, manifest, log)
    else:
        manifest = {"format": FORMAT, **ident, "columns": k["columns"], "chunks": {}}
    chunks = [tasks[a : a + chunk] for a in range(0, len(tasks), chunk)]
    todo = [i for i in range(len(chunks)) if f"{i:05d}" not in manifest["chunks"]]
    done_tasks = sum(len(chunks[i]) for i in range(len(chunks)) if i not in set(todo))
    manifest["complete"] = not todo
    _atomic_write(out / MANIFEST, json.dumps(manifest, indent=1).encode())
    if not todo:
        log(f"campaign {kind}: all {len(tasks)} tasks already in {out}")
        return manifest
    bar = Progress(kind, len(tasks), done_tasks, enabled=progress)
    client, cluster = _client(workers, scheduler)
    written = 0
    try:
        futs = {
            client.submit(
                _timed_chunk, kind, chunks[i], key=f"{kind}-{seed}-chunk-{i}", pure=False
            ): i
            for i in todo
        }
        pending = set(futs)
        stop = False
        while pending and not stop:
            for fut in sorted(_wait_some(pending), key=futs.get):
                pending.discard(fut)
                i = futs[fut]
                try:
                    rows, seconds = fut.result()
                except Exception as e:
                    for f in pending:
                        f.cancel()
                    first = chunks[i][0]["task"]
                    raise CampaignError(
                        f"campaign {kind}: chunk {i} (tasks {first}..{first + len(chunks[i]) - 1})"
                        f" failed: {type(e).__name__}: {e}"
                    ) from e
                name = _chunk_name(i)
                _write_chunk(out / "chunks" / name, rows, k["columns"])
                manifest["chunks"][f"{i:05d}"] = {
                    "file": name,
                    "first_task": chunks[i][0]["task"],
                    "n_tasks": len(chunks[i]),
                    "rows": len(rows),
                    "sha256": _sha256(out / "chunks" / name),
                    "worker_seconds": seconds[0],
                    "worker_cpu_seconds": seconds[1],
                }
                manifest["complete"] = len(manifest["chunks"]) == len(chunks)
                _atomic_write(
                    out / MANIFEST, json.dumps(manifest, indent=1, sort_keys=True).encode()
                )
                bar.update(len(chunks[i]))
                written += 1
                if max_chunks is not None and written >= max_chunks and not manifest["complete"]:
                    for f in pending:
                        f.cancel()
                    log(f"campaign {kind}: stopped after {written} chunks (re-run to resume)")
                    stop = True
                    break
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return manifest


def _wait_some(pending: set, poll_s: float = 1.0) -> list:
    """The finished futures among ``pending`` (waits at most ``poll_s``, so that Ctrl-C gets
    through between polls; an empty list when none finished)."""
    from dask.distributed import wait

    try:
        return list(wait(list(pending), timeout=poll_s, return_when="FIRST_COMPLETED").done)
    except TimeoutError:
        return []


def _timed_chunk(kind: str, tasks: list[dict]):
    # the CPU time of this thread (the task's), not of the worker's communication threads
    t0, c0 = time.perf_counter(), time.thread_time()
    rows = CT.run_chunk(kind, tasks)
    return rows, (time.perf_counter() - t0, time.thread_time() - c0)


def read_results(out):
    """All rows of the finished chunks as one pyarrow Table, in task order."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    m = _load_manifest(out)
    if m is None:
        raise CampaignError(f"{out}: no {MANIFEST}; not a campaign folder")
    schema = _arrow_schema(m["columns"])
    parts = [pq.read_table(out / "chunks" / c["file"]) for _, c in sorted(m["chunks"].items())]
    if not parts:
        return schema.empty_table()
    return pa.concat_tables(parts).sort_by([("task", "ascending")])


def detector_summary(table) -> dict:
    """Detection and firing rates of a detector campaign (truth for scoring only)."""
    import numpy as np

    c = {n: table.column(n).to_numpy(zero_copy_only=False) for n in table.column_names}
    slip = (c["label"] == "slip") & c["truth_slip"]
    normal = (c["label"] == "normal") & ~c["truth_slip"]
    lat = c["latency_s"][slip & c["declared"]]
    n_n = int(normal.sum())
    per10k = (lambda k: 1e4 * k / n_n) if n_n else (lambda k: math.nan)
    return {
        "slip_steps": int((c["label"] == "slip").sum()),
        "slips": int(slip.sum()),
        "dangerous_slips": int((slip & c["truth_dangerous"]).sum()),
        "declared": int((slip & c["declared"]).sum()),
        "fired": int((slip & c["fired"]).sum()),
        "latency_median_s": float(np.median(lat)) if lat.size else math.nan,
        "latency_p95_s": float(np.percentile(lat, 95)) if lat.size else math.nan,
        "normal_steps": n_n,
        "false_declarations": int((normal & c["declared"]).sum()),
        "false_firings": int((normal & c["fired"]).sum()),
        "false_declarations_per_10k": per10k(int((normal & c["declared"]).sum())),
        "false_firings_per_10k": per10k(int((normal & c["fired"]).sum())),
    }


def calibration_summary(table) -> dict:
    """The calibration benchmark's confusion matrix and rates: calibrate_bench.summarize on
    the campaign's rows (the scoring is the benchmark's; the per-channel hold-out and noise
    figures that a campaign row does not carry come out with no runs)."""
    from .calibrate_bench import summarize

    def finite(x):
        return x is not None and math.isfinite(x)

    rows = [
        {
            "case": r["label"],
            "rig": r["rig"],
            "seed": r["seed"],
            "noise_scale": r["noise_scale"],
            "verdict": r["verdict"],
            "named": r["named"],
            "seconds": r["seconds"],
            "gap_over_noise": r["gap_over_noise"] if finite(r["gap_over_noise"]) else 0.0,
            "parameter_error": (
                {"largest": r["parameter_error_max"]} if finite(r["parameter_error_max"]) else {}
            ),
            "holdout_ratio_measurement": (
                r["holdout_ratio_measurement"] if finite(r["holdout_ratio_measurement"]) else None
            ),
        }
        for r in table.to_pylist()
    ]
    return {"runs": len(rows), **summarize(rows)}


def write_report(kind: str, out: Path) -> list[Path]:
    """The kind's summary of a complete campaign: <out>/detector.json, calibration.json, or
    design.json and
    the envelope heat maps (slipsole_tools.campaign_design)."""
    from slipsole_common.jsonutil import jsonable

    table = read_results(out)
    if kind == "design":
        from .campaign_design import report

        return report(out, table)
    p = out / f"{kind}.json"
    summary = calibration_summary if kind == "calibration" else detector_summary
    p.write_text(json.dumps(jsonable(summary(table)), indent=1))
    return [p]


def _parse_sets(items) -> dict:
    spec = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise CT.SpecError(f"--set takes KEY=VALUE (YAML value), got {item!r}")
        spec[key.strip()] = yaml.safe_load(value)
    return spec


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kind", help=f"campaign kind: {', '.join(CT.KINDS)}")
    ap.add_argument("--out", required=True, help="output folder (re-use it to resume)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--spec", help="a YAML/JSON file with the kind's spec fields")
    ap.add_argument(
        "--set", action="append", metavar="KEY=VALUE", help="a spec field (YAML value), repeatable"
    )
    ap.add_argument("--chunk", type=int, default=10, help="tasks per chunk file")
    ap.add_argument("--workers", type=int, default=max(1, min(2, os.cpu_count() or 1)))
    ap.add_argument("--scheduler", help="address of a running dask scheduler (tcp://host:8786)")
    ap.add_argument("--max-chunks", type=int, default=None, help="stop after N chunks this run")
    ap.add_argument("--quiet", action="store_true", help="no progress line")
    a = ap.parse_args(argv)
    try:
        spec = {}
        if a.spec:
            doc = yaml.safe_load(Path(a.spec).read_text())
            if not isinstance(doc, dict):
                raise CT.SpecError(f"{a.spec}: expected a mapping of spec fields")
            spec.update(doc)
        spec.update(_parse_sets(a.set))
        m = run(
            a.kind,
            a.out,
            a.seed,
            spec,
            chunk=a.chunk,
            workers=a.workers,
            scheduler=a.scheduler,
            max_chunks=a.max_chunks,
            progress=not a.quiet,
        )
    except (CT.SpecError, CampaignError, OSError) as e:
        print(f"campaign: error: {e}", file=sys.stderr)
        return 2
    if m["complete"]:
        for p in write_report(a.kind, Path(a.out)):
            print(f"wrote {p}")
    rows = sum(c["rows"] for c in m["chunks"].values())
    state = "complete" if m["complete"] else "incomplete (re-run to resume)"
    print(f"campaign {a.kind}: {len(m['chunks'])} chunks, {rows} rows in {a.out}: {state}")
    return 0 if m["complete"] or a.max_chunks else 1


if __name__ == "__main__":
    sys.exit(main())
