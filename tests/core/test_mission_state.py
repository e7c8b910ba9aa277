"""MissionState's dict form: every field, the same as dataclasses.asdict, and back."""

from dataclasses import asdict

from spibot.core.mission_state import MissionState


def test_to_dict_has_every_field_and_round_trips():
    state = MissionState(True, True, -0.25, 1.3, False, True)
    assert state.to_dict() == asdict(state)
    assert MissionState.from_dict(state.to_dict()) == state
