"""The faults campaign: the suite expands per (type, site), rows carry the fault columns,
summary.json gains faults.<type>, summary.md its table; a CI smoke runs it for real."""

import pytest

from spibot.commands.campaign import summary_markdown
from spibot.experiments.campaign import (
    fault_fields,
    fault_stats,
    load_suite,
    make_jobs,
    run_campaign,
)
from spibot.world.fault_catalog import FAULT_TYPES


def test_faults_suite_has_every_type_on_its_sites():
    suite = load_suite("faults")
    types = {e.fault_type for e in suite.entries}
    assert types == set(FAULT_TYPES)
    deck = {e.fault_type for e in suite.entries if e.scenario == "ship_deck"}
    assert deck == {n for n, t in FAULT_TYPES.items() if t.drone_fault}
    jobs = make_jobs(suite, ["affordance"], 2)
    per_type = {t: sum(j.entry.fault_type == t for j in jobs) for t in types}
    assert set(per_type.values()) == {2}  # --n counts missions per fault type
    assert all(j.config.faults for j in jobs)


def test_fault_fields_from_a_report():
    report = {
        "success": False,
        "safety": {"unsafe": False, "reasons": []},
        "faults_injected": [{"device": "imu", "kind": "dead", "t_on": 20.0}],
        "faults_detected": [
            {"t": 3.0, "device": "imu", "kind": "dead", "by": "robot"},  # before: not it
            {"t": 20.2, "device": "imu", "kind": "dead", "by": "robot"},
        ],
    }
    row = fault_fields(report, "imu_dead")
    assert row["safe_abort"] and row["fault_detected"] and row["detection_latency_s"] == 0.2
    rows = [
        row | {"success": False, "failure_reason": "x", "error": None},
        fault_fields({"success": True, "faults_injected": []}, "imu_dead")
        | {"success": True, "failure_reason": None, "error": None},
    ]
    stats = fault_stats(rows)["imu_dead"]
    assert stats["n"] == 2 and stats["success_rate"] == 0.5 and stats["safe_abort_rate"] == 0.5
    assert stats["unsafe"] == 0 and stats["detected_rate"] == 1.0  # of the armed ones


@pytest.mark.slow
def test_faults_smoke_campaign_runs_and_tables(tmp_path):
    suite = load_suite("faults_smoke")
    result = run_campaign(suite, ["affordance"], n=1, workers=2)
    faults = result.summary["faults"]
    assert set(faults) == {"servo_bus_dead", "imu_dead", "wire_snap_lift", "radio_outage_grasp"}
    for name, f in faults.items():
        assert f["n"] == 1 and f["errors"] == 0, name
        assert f["success_rate"] + f["safe_abort_rate"] + f["unsafe"] / f["n"] == 1.0
    assert faults["servo_bus_dead"]["detected_rate"] == 1.0
    assert faults["imu_dead"]["detected_rate"] == 1.0
    text = summary_markdown(result.summary | {"timing": result.summary["timing"]})
    assert "## Faults" in text and "| servo_bus_dead | safe abort | 1 |" in text
