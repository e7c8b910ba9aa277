"""One detected fault (when, which device, what kind): what both computers' fault watches report.

The robot's (`spibot.robot.fault_watch`) and the drone's (`spibot.drone.fault_watch`) watches
send each as STATUSTEXT (`text`) and list them in report.json `faults_detected` (`to_dict`).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class FaultReport:
    """One detected fault: when, which device, what kind."""

    t: float
    device: str
    kind: str

    def to_dict(self) -> dict:
        return {"t": round(self.t, 3), "device": self.device, "kind": self.kind}

    @property
    def text(self) -> str:
        return f"fault {self.device} {self.kind}"
