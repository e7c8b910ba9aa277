"""The planners behind one interface: affordance, fsm (sequential) and bt (reactive), driven
with scripted state sequences."""

import json
import math

import pytest

from spibot.core.actions import Action
from spibot.core.mission_state import MissionState
from spibot.core.planners import PLANNER_NAMES, Decision, Planner, make_planner
from spibot.core.planners.bt import BtParams
from spibot.core.planners.fsm import FsmParams
from spibot.core.selection import SelectionParams

A = Action


def ms(started=True, landed=True, theta=0.0, d=1.0, over=False, unstable=False):
    return MissionState(started, landed, theta, d, over, unstable)


def run(planner, script, dt=0.02):
    """script: list of (n_ticks, state); returns the list of actions, one per tick."""
    out, t = [], 0.0
    for n, state in script:
        for _ in range(n):
            dec = planner.decide(state, t)
            json.dumps(dec.record)
            out.append(dec.action)
            t += dt
    return out


def compress(actions):
    seq = []
    for a in actions:
        if not seq or seq[-1] != a:
            seq.append(a)
    return seq


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_make_planner_gives_a_planner(name):
    p = make_planner(name)
    assert isinstance(p, Planner) and p.name == name
    p.reset()
    dec = p.decide(ms(started=False), 0.0)
    assert isinstance(dec, Decision) and dec.action == A.IDLE
    assert dec.record["planner"] == name
    json.dumps(dec.record)
    assert make_planner(name, SelectionParams(T_d_m=0.3)) is not None


def test_make_planner_rejects_unknown_names_and_wrong_params():
    with pytest.raises(ValueError, match="unknown planner"):
        make_planner("astar")
    with pytest.raises(TypeError):
        make_planner("affordance", FsmParams())
    with pytest.raises(TypeError):
        make_planner("fsm", BtParams())


# a mission that goes the ideal way
MISSION = [
    (5, ms(started=False, landed=False)),
    (50, ms(landed=False, theta=0.6, d=1.0)),
    (50, ms(theta=0.6, d=1.0)),  # landed, badly aligned
    (50, ms(theta=0.005, d=1.0)),  # aligned, far
    (50, ms(theta=0.005, d=0.3)),  # aligned, near
    (50, ms(theta=0.0, d=0.05, over=True)),
]
IDEAL = [A.IDLE, A.STABILIZING, A.ALIGNING, A.APPROACHING, A.FORWARD_APPROACHING, A.GRASPING]


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_every_planner_follows_the_ideal_sequence(name):
    assert compress(run(make_planner(name), MISSION)) == IDEAL


def test_affordance_hysteresis_uses_and_resets_previous_action():
    p = make_planner("affordance", SelectionParams(hysteresis=0.02))
    borderline = ms(
        theta=math.radians(1.6 * 12.8 / 5.5), d=1.0
    )  # aligning wins by a hair without bonus
    p.decide(ms(theta=0.0, d=1.0), 0.0)
    assert p.decide(borderline, 0.02).action == A.APPROACHING
    p.reset()
    assert p.decide(borderline, 0.04).action == A.ALIGNING


# --- fsm -----------------------------------------------------------------------------------


def test_fsm_fresh_start_is_in_its_first_phase():
    p = make_planner("fsm")
    dec = p.decide(ms(theta=0.0, d=0.3), 0.0)  # would be forward_approach for affordance
    assert dec.action == A.STABILIZING
    assert dec.record["event"] == "mission started"


def test_fsm_is_sequential_and_commits_to_the_forward_approach():
    p = make_planner("fsm")
    acts = run(p, [(1, ms(landed=False)), (20, ms(theta=0.005, d=0.3)), (20, ms(theta=0.6, d=0.3))])
    # from aligning it passes through approaching before the forward approach, then holds it
    assert compress(acts) == [A.STABILIZING, A.ALIGNING, A.APPROACHING, A.FORWARD_APPROACHING]


def test_fsm_falls_back_to_aligning_when_heading_error_grows_a_lot():
    p = make_planner("fsm")
    acts = run(
        p,
        [
            (20, ms(theta=0.6)),
            (10, ms(theta=0.005)),
            (10, ms(theta=0.03)),  # in the hysteresis band: stays approaching
            (10, ms(theta=0.6)),  # badly aligned: back to aligning
        ],
    )
    assert compress(acts) == [A.STABILIZING, A.ALIGNING, A.APPROACHING, A.ALIGNING]


def test_fsm_debounces_landing():
    p = make_planner("fsm", FsmParams(landed_dwell_s=0.2))
    acts = run(p, [(5, ms(theta=0.6))], dt=0.02)  # 0.08 s landed: not yet
    assert set(acts) == {A.STABILIZING}
    acts = run(p, [(20, ms(theta=0.6))], dt=0.02)
    assert acts[-1] == A.ALIGNING


@pytest.mark.parametrize(
    "stuck_state, phase, timeout_field",
    [
        (ms(landed=False), A.STABILIZING, "stabilizing_timeout_s"),
        (ms(theta=0.6), A.ALIGNING, "aligning_timeout_s"),
        (ms(theta=0.005), A.APPROACHING, "approaching_timeout_s"),
        (ms(theta=0.005, d=0.3), A.FORWARD_APPROACHING, "forward_timeout_s"),
        (ms(d=0.05, over=True), A.GRASPING, "grasping_timeout_s"),
    ],
)
def test_fsm_phase_timeouts_lead_to_retry(stuck_state, phase, timeout_field):
    params = FsmParams(**{timeout_field: 2.0})
    p = make_planner("fsm", params)
    acts = run(p, [(1, ms(landed=False)), (300, stuck_state)], dt=0.02)
    assert phase in acts
    assert acts[-1] == A.RETRY
    first_retry = acts.index(A.RETRY)
    entered = acts.index(phase)
    assert 2.0 <= (first_retry - entered) * 0.02 <= 2.1  # by the clock t, not wall time


def test_fsm_retry_on_instability_then_waits_for_restart():
    p = make_planner("fsm")
    acts = run(
        p,
        [
            (20, ms(theta=0.6)),
            (1, ms(theta=0.6, unstable=True)),
            (20, ms(theta=0.6)),  # stable again, still landed: keeps waiting
            (5, ms(landed=False)),  # the drone lifts the robot: restart
            (20, ms(theta=0.6)),
        ],
    )
    assert compress(acts) == [
        A.STABILIZING,
        A.ALIGNING,
        A.RETRY,
        A.STABILIZING,
        A.ALIGNING,
    ]


def test_fsm_retry_ends_when_mission_restarts():
    p = make_planner("fsm")
    acts = run(
        p,
        [
            (5, ms(unstable=True)),
            (5, ms()),
            (2, ms(started=False)),
            (2, ms(landed=False)),
        ],
    )
    assert compress(acts) == [A.STABILIZING, A.RETRY, A.IDLE, A.STABILIZING]


def test_fsm_holds_grasp_while_reeled_in():
    p = make_planner("fsm", FsmParams(grasping_timeout_s=1.0))
    acts = run(p, [(15, ms(d=0.05, over=True)), (200, ms(landed=False, unstable=True))])
    assert compress(acts) == [A.STABILIZING, A.ALIGNING, A.GRASPING]


# --- bt ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "state, action",
    [
        (ms(started=False, unstable=True), A.IDLE),
        (ms(unstable=True, over=True), A.RETRY),
        (ms(landed=False, over=True), A.STABILIZING),
        (ms(over=True, theta=3.0), A.GRASPING),
        (ms(theta=0.6), A.ALIGNING),
        (ms(theta=0.005, d=0.3), A.FORWARD_APPROACHING),
        (ms(theta=0.005, d=1.2), A.APPROACHING),
    ],
)
def test_bt_guards_in_priority_order(state, action):
    p = make_planner("bt")
    dec = p.decide(state, 0.0)
    assert dec.action == action
    assert dec.record["tip"] == action.value
    assert dec.record["root_status"] == "RUNNING"


def test_bt_is_reactive_with_no_memory_of_phases():
    p = make_planner("bt")
    acts = run(
        p, [(2, ms(theta=0.005, d=0.3)), (2, ms(theta=0.005, d=1.2)), (2, ms(unstable=True))]
    )
    assert compress(acts) == [A.FORWARD_APPROACHING, A.APPROACHING, A.RETRY]
    p.reset()
    assert p.decide(ms(theta=0.6), 1.0).action == A.ALIGNING


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_every_planner_exposes_the_tilt_threshold(name):
    p = make_planner(name, SelectionParams(tilt_threshold_rad=0.3))
    assert p.params.tilt_threshold_rad == 0.3
