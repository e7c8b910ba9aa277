"""Is the peer still there? The link-loss watch both programs run on what they hear.

The robot and the drone each feed it the times they heard the other (a HEARTBEAT, 1 Hz both
ways, or any accepted app message) and call `update(t, state)` once per loop. Silence longer
than `timeout_s` is a loss; the next frame heard restores the link. What to do about a loss is
the program's decision (the robot stops, the drone holds); this only tells when, and keeps one
`LinkLossEvent` per loss for the mission report.

Memory is bounded whatever the radio does: two timestamps, a counter and the newest
`max_events` losses (an event is made per loss, never per frame).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import StrEnum

MAX_LINK_LOSS_EVENTS = 100  # a mission has a handful; a link flapping all day keeps the newest


class LinkChange(StrEnum):
    LOST = "lost"
    RESTORED = "restored"


@dataclass
class LinkLossEvent:
    """One loss: from the last frame heard to the first frame heard again."""

    t_last_heard: float  # the last frame from the peer (or the first update, if none ever came)
    t_lost: float  # when the silence passed the timeout: the program's failsafe began
    state_lost: str  # what the program was doing then (robot: mode/action, drone: phase)
    response: str = ""  # what the program did about it (set by the program)
    t_restored: float | None = None  # first frame heard again; None while still silent
    state_restored: str | None = None

    @property
    def silence_s(self) -> float | None:
        """How long nothing was heard (None while the loss lasts)."""
        if self.t_restored is None:
            return None
        return self.t_restored - self.t_last_heard

    def to_dict(self) -> dict[str, object]:
        """Plain JSON data for the mission report."""
        silence = self.silence_s
        return {
            "t_last_heard": round(self.t_last_heard, 3),
            "t_lost": round(self.t_lost, 3),
            "t_restored": None if self.t_restored is None else round(self.t_restored, 3),
            "silence_s": None if silence is None else round(silence, 3),
            "state_lost": self.state_lost,
            "state_restored": self.state_restored,
            "response": self.response,
        }


class LinkWatch:
    """Call `heard(t)` for every frame from the peer, `update(t, state)` once per loop."""

    def __init__(self, timeout_s: float, max_events: int = MAX_LINK_LOSS_EVENTS) -> None:
        if timeout_s <= 0:
            raise ValueError("timeout_s must be positive")
        self.timeout_s = timeout_s
        self.last_heard_t: float | None = None
        self.losses = 0  # every loss, also those no longer kept in `events`
        self.longest_silence_s = 0.0  # longest gap between frames heard (lost or not)
        self._t_first: float | None = None
        self._events: deque[LinkLossEvent] = deque(maxlen=max_events)
        self._current: LinkLossEvent | None = None

    @property
    def lost(self) -> bool:
        return self._current is not None

    @property
    def current(self) -> LinkLossEvent | None:
        """The loss under way (its `response` is the program's to set), None while alive."""
        return self._current

    @property
    def events(self) -> list[LinkLossEvent]:
        """The newest losses, oldest first (the one under way included)."""
        return list(self._events)

    def heard(self, t: float) -> None:
        """A frame from the peer arrived at t (out-of-order times are ignored)."""
        previous = self.last_heard_t if self.last_heard_t is not None else self._t_first
        if previous is not None:
            self.longest_silence_s = max(self.longest_silence_s, t - previous)
        if self.last_heard_t is None or t > self.last_heard_t:
            self.last_heard_t = t

    def silent_for(self, t: float) -> float:
        """Seconds since the last frame heard (since the first update if none ever came)."""
        ref = self.last_heard_t if self.last_heard_t is not None else self._t_first
        return 0.0 if ref is None else max(0.0, t - ref)

    def update(self, t: float, state: str) -> LinkChange | None:
        """Judge the link at t; returns the change it made, if any."""
        if self._t_first is None:
            self._t_first = t
        current = self._current
        if current is None:
            if self.silent_for(t) <= self.timeout_s:
                return None
            ref = self.last_heard_t if self.last_heard_t is not None else self._t_first
            self._current = LinkLossEvent(t_last_heard=ref, t_lost=t, state_lost=state)
            self._events.append(self._current)
            self.losses += 1
            return LinkChange.LOST
        if self.last_heard_t is not None and self.last_heard_t > current.t_last_heard:
            current.t_restored = self.last_heard_t
            current.state_restored = state
            self._current = None
            return LinkChange.RESTORED
        return None
