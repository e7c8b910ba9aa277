"""End-to-end missions in the MuJoCo world, judged by simulation ground truth."""

from __future__ import annotations

import pytest

from spibot.experiments.mission import MissionConfig, run_mission

# One seed per terrain that completes the mission with the current code: an end-to-end
# regression check of the whole chain (world, sensors, link, estimator, planner, behaviours,
# drone, ground-truth judge). Success *rates* are measured by campaigns over many seeds
# (docs/results.md), not by these examples.
TERRAIN_SEEDS = {
    "flat": 2011,
    "pontoon": 1000,
    "grass": 1003,
    "coastal_mats": 1006,
    "ship_deck": 2001,  # SS3; retrieved on the second landing
}


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "seed"), sorted(TERRAIN_SEEDS.items()))
def test_seeded_mission_succeeds_on_every_terrain(scenario, seed):
    report = run_mission(scenario, seed=seed).report
    assert report["success"], report["failure_reason"]
    assert report["claimed_success"]
    assert report["ground_time_s"] is not None and 3.0 < report["ground_time_s"] < 40.0
    final = report["truth_final"]
    assert final["target_lift_m"] >= 0.3 and final["target_touching_robot"]
    # the report's contract keys
    for key in (
        "scenario",
        "seed",
        "planner",
        "attempts",
        "retries",
        "mission_time_s",
        "failure_reason",
        "actions",
        "trajectory",
    ):
        assert key in report
    traj = report["trajectory"]
    assert len(traj) >= 10 * report["mission_time_s"] * 0.9  # >= 10 Hz
    assert {a["action"] for a in report["actions"]} >= {"approaching", "grasping"}


@pytest.mark.slow
def test_held_case_does_not_creep_out_on_the_way_up():
    # flat 2000: an off-centre grip; with the scene's pyramidal friction cones the lightly
    # pressed legs slid, the case crept ~10 cm down the feet during the reel-in and fell out
    # after the drone had verified it (a false claim). Elliptic cones while airborne fix it.
    cones: set[int] = set()
    report = run_mission(
        "flat", seed=2000, on_step=lambda world, rec: cones.add(int(world.model.opt.cone))
    ).report
    assert report["success"], report["failure_reason"]
    assert cones == {0, 1}  # pyramidal on the ground, elliptic while holding the case aloft
    # (With airborne_elliptic_cones=False this seed ends "target not held (success)".)


def test_same_seed_same_mission():
    cfg = MissionConfig(max_sim_time_s=45.0)
    a = run_mission("flat", seed=3, config=cfg).report
    b = run_mission("flat", seed=3, config=cfg).report
    assert a["trajectory"] == b["trajectory"]
    assert a["actions"] == b["actions"]


def test_logging_does_not_change_the_mission(tmp_path):
    # Status reads for the MCAP log must be pure: once they grew the tracker's variance, so a
    # logged mission (spibot mission) and an unlogged one (campaigns) took different paths.
    cfg = MissionConfig(max_sim_time_s=60.0)
    plain = run_mission("coastal_mats", seed=1005, config=cfg).report
    logged = run_mission("coastal_mats", seed=1005, config=cfg, log_path=tmp_path / "l.mcap").report
    assert plain["trajectory"] == logged["trajectory"]
    assert plain["actions"] == logged["actions"]


def _kidnap_target_when_grasping(state: dict):
    """Step hook: each time the legs finish closing, the case is snatched from under them."""

    def callback(world, rec) -> None:
        judging = rec.grasp_phase == "judging"
        if judging and not state["was_judging"]:
            adr = world.model.jnt_qposadr[world.model.joint("target_root").id]
            world.data.qpos[adr : adr + 2] += (0.6, 0.0)
            state["kidnaps"] += 1
        state["was_judging"] = judging

    return callback


def test_failed_grasp_backs_off_then_retries_and_never_claims_success():
    # The legs close on nothing (the case is moved 0.6 m away as they close): the grasp
    # check fails from position error; the robot backs off and comes over the case again;
    # when that grasp fails too it asks the drone for a retry.
    state = {"kidnaps": 0, "was_judging": False}
    cfg = MissionConfig(max_sim_time_s=110.0)
    report = run_mission(
        "flat", seed=1, config=cfg, on_step=_kidnap_target_when_grasping(state)
    ).report
    assert state["kidnaps"] >= 2
    sent = [e["sent"] for e in report["robot_events"]]
    assert "RetryRequest:grasp_failed" in sent
    assert "GraspConfirmed" not in sent[: sent.index("RetryRequest:grasp_failed")]
    assert report["retries"] >= 1
    assert not (report["claimed_success"] and not report["success"])


def test_uneven_landing_tilts_requests_a_retry_is_relanded_and_succeeds():
    # The paper's Fig. 5 story: the first landing on a mound tilts the robot past the
    # threshold, it requests a retry, the drone reels it in, repositions it and lands it
    # again, and the second attempt retrieves the case.
    report = run_mission("uneven_landing", seed=1).report
    sent = [e["sent"] for e in report["robot_events"]]
    assert sent[0] == "RetryRequest:unstable" and report["robot_events"][0]["attempt"] == 1
    assert report["drone"]["retry_reasons"][0] == "retry_request:unstable"
    assert "GraspConfirmed" in sent and report["attempts"] == 2
    assert report["success"] and report["claimed_success"]
