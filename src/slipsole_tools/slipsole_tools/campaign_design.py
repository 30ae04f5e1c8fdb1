"""The design envelope from a ``design`` campaign: what fraction of the dangerous slips the
armed sole keeps below both limits, per valve flow x detection latency (x mass x height).

A slip is dangerous when, disarmed, its peak speed after the onset exceeds 0.5 m/s or its
slide exceeds 10 cm (``slipsole_detector.impulse.slip_severity``); it is made safe when,
armed, both stay below. Fractions carry a 95 % Wilson score interval over the dangerous
slips of the cell.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np

FACTORS = ("flow_multiplier", "latency_s", "body_mass_kg", "bladder_height_m")
LABELS = {
    "flow_multiplier": "valve flow multiplier (x thesis prototype)",
    "latency_s": "detection latency after onset [ms]",
    "body_mass_kg": "wearer mass [kg]",
    "bladder_height_m": "bladder height [mm]",
}
SCALE = {"latency_s": 1e3, "bladder_height_m": 1e3}


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k/n (NaN, NaN for n = 0)."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def _cols(table) -> dict:
    return {n: table.column(n).to_numpy(zero_copy_only=False) for n in table.column_names}


def _cell(c, mask) -> dict:
    dang = mask & c["disarmed_dangerous"]
    n = int(dang.sum())
    k = int((dang & ~c["armed_dangerous"]).sum())
    lo, hi = wilson(k, n)
    return {
        "dangerous": n,
        "made_safe": k,
        "fraction_safe": k / n if n else math.nan,
        "ci95": [lo, hi],
    }


def summarise(table) -> dict:
    """The envelope as JSON: each factor's levels, every cell, and the pooled pair maps."""
    c = _cols(table)
    levels = {f: sorted(set(c[f].tolist())) for f in FACTORS}
    disarmed = {}
    for m, h in itertools.product(levels["body_mass_kg"], levels["bladder_height_m"]):
        sel = (c["body_mass_kg"] == m) & (c["bladder_height_m"] == h)
        first = sel & (c["flow_multiplier"] == levels["flow_multiplier"][0])
        first &= c["latency_s"] == levels["latency_s"][0]
        disarmed[f"{m:g} kg, {h * 1e3:g} mm"] = {
            "slips": int(first.sum()),
            "truth_slips": int((first & c["truth_slip"]).sum()),
            "dangerous_disarmed": int((first & c["disarmed_dangerous"]).sum()),
        }
    cells = []
    for combo in itertools.product(*(levels[f] for f in FACTORS)):
        mask = np.ones(table.num_rows, bool)
        for f, v in zip(FACTORS, combo):
            mask &= c[f] == v
        cells.append({**dict(zip(FACTORS, combo)), **_cell(c, mask)})
    pairs = {}
    for a, b in itertools.combinations(FACTORS, 2):
        if len(levels[a]) < 2 or len(levels[b]) < 2:
            continue
        grid = []
        for va in levels[a]:
            row = []
            for vb in levels[b]:
                row.append(_cell(c, (c[a] == va) & (c[b] == vb)))
            grid.append(row)
        pairs[f"{a} x {b}"] = {"rows": a, "columns": b, "cells": grid}
    # smallest flow / largest latency reaching 90 % (pooled over mass and height)
    envelope = {}
    for lat in levels["latency_s"]:
        ok = [
            f
            for f in levels["flow_multiplier"]
            if _cell(c, (c["latency_s"] == lat) & (c["flow_multiplier"] == f))["fraction_safe"]
            >= 0.9
        ]
        envelope[f"{lat * 1e3:g} ms"] = min(ok) if ok else None
    return {
        "definition": "dangerous: disarmed peak speed after onset > 0.5 m/s or slide > 10 cm; "
        "made safe: armed, both below (valves open `latency` after the true onset)",
        "levels": levels,
        "population": disarmed,
        "cells": cells,
        "pairs": pairs,
        "smallest_flow_for_90pct_per_latency": envelope,
    }


def figure(summary: dict, path: Path) -> list[Path]:
    """One heat map per pair of factors with more than one level (pooled over the others)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for pair in summary["pairs"].values():
        a, b = pair["rows"], pair["columns"]
        la, lb = summary["levels"][a], summary["levels"][b]
        frac = np.array([[x["fraction_safe"] for x in row] for row in pair["cells"]], float)
        fig, ax = plt.subplots(figsize=(1.3 * len(lb) + 2.5, 0.8 * len(la) + 2.0))
        im = ax.imshow(frac, origin="lower", vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto")
        for i, j in itertools.product(range(len(la)), range(len(lb))):
            x = pair["cells"][i][j]
            txt = "-" if not x["dangerous"] else f"{100 * x['fraction_safe']:.0f} %"
            ax.text(
                j,
                i,
                f"{txt}\n{x['made_safe']}/{x['dangerous']}",
                ha="center",
                va="center",
                fontsize=7,
                color="w" if frac[i, j] < 0.6 else "k",
            )
        ax.set_xticks(range(len(lb)), [f"{v * SCALE.get(b, 1):g}" for v in lb])
        ax.set_yticks(range(len(la)), [f"{v * SCALE.get(a, 1):g}" for v in la])
        ax.set(xlabel=LABELS[b], ylabel=LABELS[a], title="dangerous slips made safe")
        fig.colorbar(im, ax=ax, label="fraction made safe")
        fig.tight_layout()
        out = path.with_name(f"{path.stem}_{a}_x_{b}.png")
        fig.savefig(out, dpi=110)
        plt.close(fig)
        written.append(out)
    return written


def report(out: Path, table) -> list[Path]:
    """Write <out>/design.json and the heat maps beside it; the paths written."""
    from slipsole_common.jsonutil import jsonable

    s = summarise(table)
    p = out / "design.json"
    p.write_text(json.dumps(jsonable(s), indent=1))
    return [p, *figure(s, out / "envelope.png")]
