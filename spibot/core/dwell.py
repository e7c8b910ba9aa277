""" "Held since": true once a condition has held continuously for a set time."""

from __future__ import annotations


class Dwell:
    """True once a condition has held continuously for `duration_s` (time passed in)."""

    def __init__(self, duration_s: float) -> None:
        self.duration_s = duration_s
        self._since: float | None = None

    @property
    def since(self) -> float | None:
        """When the condition started holding (None while it does not)."""
        return self._since

    def update(self, t: float, condition: bool) -> bool:
        if not condition:
            self._since = None
            return False
        if self._since is None:
            self._since = t
        return t - self._since >= self.duration_s

    def has_held(self, t: float) -> bool:
        """`update`'s answer at a later `t` without a new reading of the condition."""
        return self._since is not None and t - self._since >= self.duration_s

    def held_for(self, t: float) -> float:
        """Seconds the condition has held at `t` (0 while it does not)."""
        return 0.0 if self._since is None else t - self._since

    def reset(self) -> None:
        self._since = None

    def restart(self, t: float) -> None:
        """The condition holds from `t` on (whether or not it held before)."""
        self._since = t
