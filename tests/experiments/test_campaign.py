"""Campaigns: suite files, job assignment, determinism across workers, summary contract.

Most tests use `fake_mission`, a module-level (picklable) stand-in that returns report dicts
as a deterministic function of the episode, so the campaign machinery is tested without
physics; one test runs a real short mission through the same path.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from spibot.config import ConfigError
from spibot.core.planners import PLANNER_NAMES
from spibot.experiments.campaign import (
    TIMING_FIELDS,
    aggregate,
    builtin_suites,
    entry_sequence,
    episode_for,
    load_suite,
    make_jobs,
    run_campaign,
    run_job,
)

REQUIRED_PLANNER_KEYS = {
    "success_rate",
    "success_ci95",
    "ground_time_s",
    "retries_per_mission",
    "action_switches_per_s",
    "failures",
    "n",
}
SPEED = {"affordance": 0.15, "fsm": 0.12, "bt": 0.12}


def fake_mission(scenario, seed, planner, config, spec) -> dict:
    """Deterministic report from the episode: success and time depend on seed and planner."""
    rng = np.random.default_rng([seed, PLANNER_NAMES.index(planner)])
    first = spec.landings[0]
    distance = math.hypot(first.x - spec.target.x, first.y - spec.target.y)
    retries = int(rng.random() < 0.2)
    success = bool(rng.random() < (0.9 if planner == "affordance" else 0.7))
    claimed = success if rng.random() < 0.9 else not success
    ground = distance / SPEED[planner] + 2.0 + rng.random() if success else None
    return {
        "scenario": spec.scenario,
        "seed": seed,
        "planner": planner,
        "success": success,
        "claimed_success": claimed,
        "attempts": 1 + retries,
        "retries": retries,
        "ground_time_s": ground,
        "mission_time_s": 40.0 + rng.random(),
        "failure_reason": None if success else ("gave_up_attempts" if seed % 2 else "link_lost"),
        "action_switches": 5,
        "action_switches_per_s": 0.2 + 0.1 * rng.random(),
        "ground_phase_s": 20.0,
        "sim_time_s": 60.0,
        "episode": {
            "target": {"x": spec.target.x, "y": spec.target.y, "yaw": spec.target.yaw},
            "landings": [{"x": p.x, "y": p.y, "yaw": p.yaw} for p in spec.landings],
            "sea_state": spec.params.deck.sea_state,
        },
        "drone": {
            "drop_points": [[p.x, p.y] for p in spec.landings[: 1 + retries]],
            "retry_reasons": ["grasp_not_verified:20.1N"] * retries,
        },
    }


def broken_mission(scenario, seed, planner, config, spec) -> dict:
    if seed == 1:
        raise RuntimeError("simulated crash")
    return fake_mission(scenario, seed, planner, config, spec)


FAKE = f"{__name__}:fake_mission"


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in rows]


def test_builtin_suites_load_and_validate():
    assert {"smoke", "paper", "hard"} <= set(builtin_suites())
    paper = load_suite("paper")
    assert {e.scenario for e in paper.entries} == {"pontoon", "grass", "coastal_mats"}
    hard = load_suite("hard")
    assert {e.sea_state for e in hard.entries} >= {"SS3", "SS4"}
    for j in range(len(hard.entries)):
        cfg = hard.mission_config(j)
        assert cfg.link.loss_good == pytest.approx(0.0946)
        spec = episode_for(hard.entries[j], 3)
        assert spec.perception.latency_s == (0.25, 0.45)
        assert spec.wind.turbulence_intensity >= 0.25
    smoke = load_suite("smoke")
    assert 2 <= len(smoke.entries) <= 3 and smoke.mission_config(0).drone.max_attempts == 1
    # Unset fields keep their defaults: the smoke suite only shortens the clock.
    assert smoke.mission_config(0).link.loss_good == pytest.approx(0.005)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "suite.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ("entries:\n  - scenario: flat\n    config: {link: {loss_good: 2.0}}\n", "loss_good"),
        ("entries:\n  - scenario: flat\n    wieght: 2\n", "wieght"),
        ("entries:\n  - scenario: moon\n", "unknown scenario 'moon'"),
        (
            "entries:\n  - scenario: grass\n    scenario_overrides: {wind_speed_mps: [5, 1]}\n",
            "wind_speed_mps",
        ),
        ("entries:\n  - scenario: flat\n    perception: {dropout_prob: 3}\n", "dropout_prob"),
        ("entries: []\n", "entries"),
        ("entries:\n  - scenario: flat\n    weight: 0\n", "weight"),
    ],
)
def test_bad_suite_names_the_field(tmp_path, body, needle):
    path = _write(tmp_path, "name: bad\n" + body)
    with pytest.raises(ConfigError) as info:
        load_suite(path)
    assert needle in str(info.value)
    assert str(path) in str(info.value)


def test_unknown_suite_name_lists_the_shipped_ones():
    with pytest.raises(ConfigError, match="smoke"):
        load_suite("nonesuch")


def test_entry_sequence_is_fixed_and_proportional():
    seq = entry_sequence([2, 2, 1], 50)
    assert [seq.count(j) for j in range(3)] == [20, 20, 10]
    assert entry_sequence([2, 2, 1], 7) == seq[:7]  # prefixes agree: seed -> entry fixed
    for n in range(1, 50):
        counts = [seq[:n].count(j) for j in range(3)]
        assert all(abs(c - n * w / 5) < 1 for c, w in zip(counts, [2, 2, 1], strict=True))


def test_planners_share_seeds_and_worlds():
    suite = load_suite("paper")
    jobs = make_jobs(suite, PLANNER_NAMES, 6, seed_base=100)
    by = {p: [(j.seed, j.entry_index) for j in jobs if j.planner == p] for p in PLANNER_NAMES}
    assert by["affordance"] == by["fsm"] == by["bt"]
    assert [s for s, _ in by["fsm"]] == list(range(100, 106))


def test_summary_contract_and_worker_independence(tmp_path):
    suite = load_suite("paper")
    one = run_campaign(suite, PLANNER_NAMES, 8, seed_base=10, workers=1, mission_fn=FAKE)
    two = run_campaign(suite, PLANNER_NAMES, 8, seed_base=10, workers=2, mission_fn=FAKE)
    assert _strip(one.rows) == _strip(two.rows)
    a = {k: v for k, v in one.summary.items() if k != "timing"}
    b = {k: v for k, v in two.summary.items() if k != "timing"}
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    # The pool ran the jobs in other processes (how many it used is up to the scheduler).
    assert os.getpid() not in {r["worker"] for r in two.rows}
    assert {r["worker"] for r in one.rows} == {os.getpid()}
    planners = one.summary["planners"]
    assert list(planners) == list(PLANNER_NAMES)
    for name, p in planners.items():
        assert set(p) >= REQUIRED_PLANNER_KEYS
        assert p["n"] == 8
        rows = [r for r in one.rows if r["planner"] == name]
        k = sum(r["success"] for r in rows)
        assert p["success_rate"] == k / 8
        lo, hi = p["success_ci95"]
        assert lo <= k / 8 <= hi
        assert set(p["ground_time_s"]) >= {"median", "p90"}
        assert sum(p["failures"].values()) == 8 - k
        assert isinstance(p["retries_per_mission"], float)
        # retry reasons over all attempts, the load detail dropped
        assert p["retry_reasons"] == (
            {"grasp_not_verified": sum(r["retries"] for r in rows)}
            if any(r["retries"] for r in rows)
            else {}
        )
        assert p["oracle"]["median_ratio"] > 1.0  # the fake walks slower than the gait's top
        c = p["claimed_vs_true"]
        assert sum(c.values()) == 8
    assert [(r["planner"], r["seed"]) for r in one.rows] == sorted(
        (r["planner"], r["seed"]) for r in one.rows
    )
    pair = one.summary["paired"]["affordance vs fsm"]
    s = pair["success"]
    assert s["both"] + s["only_a"] + s["only_b"] + s["neither"] == 8
    # The fake affordance walks faster than fsm on the same landing: negative differences.
    if pair["ground_time_diff_s"]["n_pairs"]:
        assert pair["ground_time_diff_s"]["median_diff"] < 0
    assert set(one.summary["by_scenario"]["bt"]) == {"pontoon", "grass", "coastal_mats"}


def test_aggregate_independent_of_row_order():
    suite = load_suite("smoke")
    result = run_campaign(suite, ["affordance", "bt"], 5, mission_fn=FAKE)
    shuffled = list(reversed(result.rows))
    assert aggregate(shuffled) == aggregate(result.rows)


def test_crashing_mission_becomes_an_error_row():
    suite = load_suite("smoke")
    result = run_campaign(suite, ["fsm"], 3, mission_fn=f"{__name__}:broken_mission")
    bad = [r for r in result.rows if r["error"]]
    assert [r["seed"] for r in bad] == [1]
    assert "simulated crash" in bad[0]["error"]
    assert result.summary["planners"]["fsm"]["errors"] == 1
    assert result.summary["planners"]["fsm"]["failures"].get("error") == 1


def test_hard_suite_overrides_reach_the_mission():
    suite = load_suite("hard")
    job = make_jobs(suite, ["affordance"], 1, mission_fn=FAKE)[0]
    assert job.config.link.loss_good == pytest.approx(0.0946)
    row = run_job(job)
    assert row["error"] is None and row["sea_state"] == "SS3"


def test_campaign_command_writes_files(tmp_path):
    from rich.console import Console

    from spibot.commands.campaign import run_campaign_command

    with open(tmp_path / "console.txt", "w") as fh:
        console = Console(file=fh, width=200)
        summary = run_campaign_command(
            suite="smoke",
            n=4,
            planner="all",
            workers=1,
            backend="local",
            address=None,
            seed_base=0,
            out=tmp_path / "out",
            mission_fn=FAKE,
            console=console,
        )
    out = tmp_path / "out"
    for name in ("summary.json", "missions.jsonl", "summary.md", "ground_times.png", "success.png"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "summary.json").read_text())["planners"] == summary["planners"]
    assert len((out / "missions.jsonl").read_text().splitlines()) == 12
    md = (out / "summary.md").read_text()
    assert "affordance vs fsm" in md and "| planner |" in md
    printed = (tmp_path / "console.txt").read_text()
    assert "Per planner" in printed
    # Not a terminal: plain progress lines instead of a bar; the partial rows file is gone.
    assert "12/12 missions done" in printed
    assert not (out / "missions.partial.jsonl").exists()
    with pytest.raises(ConfigError, match="planner"):
        run_campaign_command("smoke", 1, "nope", 1, "local", None, 0, tmp_path / "x")
    with pytest.raises(ConfigError, match="backend"):
        run_campaign_command(
            "smoke", 1, "fsm", 1, "slurm", None, 0, tmp_path / "x", mission_fn=FAKE
        )


@pytest.mark.slow
def test_real_short_mission_through_the_campaign_path():
    suite = load_suite("smoke")
    job = make_jobs(suite, ["affordance"], 1, seed_base=0)[0]
    row = run_job(job)
    assert row["error"] is None, row["error"]
    assert row["scenario"] == "flat"
    assert row["sim_time_s"] > 0
    assert row["oracle"] is not None and row["oracle"]["oracle_s"] > 1.4
    if row["success"]:
        assert row["ground_time_s"] >= row["oracle"]["oracle_s"]
