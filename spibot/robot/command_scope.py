"""Which mission and attempt the robot works for, and which drone commands belong to it.

Every command carries (mission_id, attempt) (docs/link_security.md, "Commands"). Signing
already stops a stranger and a replay; the scope stops a genuine but stale command, e.g. a
late retransmission of the previous attempt's AbortMission, or an old mission's StartMission
if the signing state was lost:
- StartMission of the current scope: a repeat (the drone repeats every command): nothing;
- StartMission of the current mission with a later attempt, or of a mission never seen: new;
- anything else (an earlier attempt, a mission already left): stale, ignored and counted;
- AbortMission: only of the current scope; another is ignored and counted.
Mission id 0 means "unscoped" and is a mission like any other here (older senders, tests).
"""

from __future__ import annotations

from collections import deque
from enum import StrEnum

from spibot.core.messages import AbortMission, StartMission

PAST_MISSIONS_KEPT = 16  # missions left behind that a StartMission may not bring back


class StartVerdict(StrEnum):
    NEW = "new"
    REPEAT = "repeat"
    STALE = "stale"


class CommandScope:
    """The robot's current (mission_id, attempt) and the count of commands it ignored."""

    def __init__(self) -> None:
        self.mission_id = 0
        self.attempt = 0
        self.ignored: dict[str, int] = {"StartMission": 0, "AbortMission": 0}
        self._past_missions: deque[int] = deque(maxlen=PAST_MISSIONS_KEPT)

    @property
    def scope(self) -> tuple[int, int]:
        return (self.mission_id, self.attempt)

    def judge_start(self, msg: StartMission) -> StartVerdict:
        """What a StartMission means for the robot; a stale one is counted here."""
        if (msg.mission_id, msg.attempt) == self.scope:
            return StartVerdict.REPEAT
        if msg.mission_id == self.mission_id:
            fresh = msg.attempt > self.attempt
        else:
            fresh = msg.mission_id not in self._past_missions
        if not fresh:
            self.ignored["StartMission"] += 1
            return StartVerdict.STALE
        return StartVerdict.NEW

    def adopt(self, msg: StartMission) -> None:
        """Work for this StartMission's scope from now on."""
        if msg.mission_id != self.mission_id:
            self._past_missions.append(self.mission_id)
        self.mission_id, self.attempt = msg.mission_id, msg.attempt

    def accepts_abort(self, msg: AbortMission) -> bool:
        """An AbortMission counts only for the current scope (another one is counted)."""
        if (msg.mission_id, msg.attempt) == self.scope:
            return True
        self.ignored["AbortMission"] += 1
        return False
