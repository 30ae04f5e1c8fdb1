"""`make reproduce`: results.json has one well-formed object per thesis result R1-R11."""

import json

import pytest

from slipsole_tools import reproduce


@pytest.mark.slow  # every thesis result: ~40-80 s
def test_reproduce_writes_results_table_and_figures(tmp_path):
    res = reproduce.reproduce(tmp_path, figures=True)
    data = json.loads((tmp_path / "results.json").read_text())
    assert [r["id"] for r in data] == [f"R{i}" for i in range(1, 12)]
    keys = {"id", "quantity", "value", "unit", "thesis_value", "tolerance", "pass", "calibrated"}
    for r in data:
        assert keys <= set(r)
        assert isinstance(r["pass"], bool)
    # only R2 may be calibrated, and the stored default sole carries its calibration
    assert [r["id"] for r in data if r["calibrated"]] == ["R2"]
    r2 = data[1]
    assert r2["calibrated"] == "valves.lohms" and r2["stored_matches"] is True
    # every result that passes today must keep passing (measured 2026-12-16: R1, R2, R4, R6,
    # R8, R9, R10 pass; R3, R5, R7, R11 are the thesis' open discrepancies, docs/plant.md)
    by_id = {r["id"]: r for r in data}
    for rid in ("R1", "R2", "R4", "R6", "R8", "R9", "R10"):
        assert by_id[rid]["pass"], (rid, by_id[rid]["value"], by_id[rid]["thesis_value"])
    md = (tmp_path / "results.md").read_text()
    assert md.count("\n| R") == 11
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(pngs) >= 8
    assert len(res) == 11
