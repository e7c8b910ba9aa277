"""The report's `link` block: what the radio did, and what each side accepted or refused.

Keys (docs/mission.md): `channel` (the simulated radio's counters per direction),
`robot_endpoint` / `drone_endpoint` (every counter of each LinkEndpoint), `robot` / `drone`
(the per-side verdicts a reader looks at first: frames accepted, rejected by reason,
heartbeats, link losses), and `robot_failsafes` / `drone_failsafes`: each program's link-loss
events (when the silence began and ended, what the program was doing, what it did about it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from spibot.link.endpoint import LinkEndpoint
from spibot.link.sik_channel import SikChannel

SIDE_COUNTERS = (
    "frames_accepted",
    "rejected_unsigned",
    "rejected_bad_signature",
    "rejected_replay",
    "rejected_v1",
    "rejected_other",
    "heartbeats_received",
    "link_losses",
)
# The robot runtime and the drone's MissionSummary keep their link-loss events under this
# name (spibot.core.estimation.link_watch.LinkLossEvent, or its to_dict()). Read with getattr:
# a program without link failsafes simply has no such block in the report.
FAILSAFE_ATTRIBUTE = "link_losses"


def side_counters(stats: Mapping[str, Any]) -> dict[str, int]:
    """The per-side verdict counters of one endpoint's `stats`."""
    return {name: int(stats.get(name, 0)) for name in SIDE_COUNTERS}


def failsafe_events(program: object) -> list[dict] | None:
    """The link-loss events `program` keeps, as plain dicts; None if it keeps none."""
    events = getattr(program, FAILSAFE_ATTRIBUTE, None)
    if events is None:
        return None
    return [_plain(event) for event in events]


def _plain(event: object) -> dict:
    if isinstance(event, Mapping):
        return dict(event)
    to_dict = getattr(event, "to_dict", None)
    if callable(to_dict):
        return dict(to_dict())
    return dict(vars(event))


def link_block(
    channel: SikChannel,
    robot_link: LinkEndpoint,
    drone_link: LinkEndpoint,
    robot: object,
    drone_summary: object,
) -> dict:
    """The report's `link` dict (keys in the order of the module docstring).

    `robot`: the RobotRuntime; `drone_summary`: the drone's MissionSummary (or None).
    """
    block: dict[str, Any] = {
        "channel": channel.stats,
        "robot_endpoint": robot_link.stats,
        "drone_endpoint": drone_link.stats,
        "robot": side_counters(robot_link.stats),
        "drone": side_counters(drone_link.stats),
    }
    for side, program in (("robot", robot), ("drone", drone_summary)):
        events = failsafe_events(program)
        if events is not None:
            block[f"{side}_failsafes"] = events
    return block
