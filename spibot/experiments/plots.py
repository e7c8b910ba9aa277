"""Mission pictures in the style of the paper: Fig. 5 (timeline) and Fig. 6 (trajectory).

Both read only the mission report dict, so they can be redrawn from a saved report.json.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

# Colours of the paper's Fig. 5: orange, yellow, green, blue, dark blue, red.
ACTION_COLOURS = {
    "idle": "#dddddd",
    "stabilizing": "#f28e2b",
    "aligning": "#f1ce63",
    "approaching": "#59a14f",
    "forward_approaching": "#4e79a7",
    "grasping": "#1f3a68",
    "retry": "#e15759",
    "retrieving": "#b07aa1",
}


GROUND_ACTIONS = ("stabilizing", "aligning", "approaching", "forward_approaching", "grasping")


def _trajectory_arrays(report: dict) -> np.ndarray:
    traj = np.asarray(report.get("trajectory") or [], dtype=float)
    return traj.reshape(-1, 4) if traj.size else np.zeros((0, 4))


def ground_window(report: dict, margin_s: float = 3.0) -> tuple[float, float] | None:
    """From the first ground-phase action to the last one (the part Fig. 5 and 6 show)."""
    segs = [a for a in report.get("actions", []) if a["action"] in GROUND_ACTIONS + ("retry",)]
    if not segs:
        return None
    return segs[0]["t_start"] - margin_s, segs[-1]["t_end"] + margin_s


def plot_timeline(report: dict, path: Path) -> Path:
    """Distance and heading error to the target vs time, with bands coloured by action."""
    traj = _trajectory_arrays(report)
    fig, (ax_d, ax_h) = plt.subplots(2, 1, sharex=True, figsize=(10, 5.5))
    if len(traj):
        t, x, y, yaw = traj.T
        distance = np.hypot(x, y)
        # Heading error: bearing of the target seen from the robot, minus the robot's yaw.
        bearing_to_target = np.arctan2(-y, -x)
        heading_error = np.degrees(np.angle(np.exp(1j * (bearing_to_target - yaw))))
        ax_d.plot(t, distance, color="black", lw=1.4, label="ground truth")
        ax_h.plot(t, heading_error, color="black", lw=1.4)
    for seg in report.get("actions", []):
        colour = ACTION_COLOURS.get(seg["action"], "#cccccc")
        for ax in (ax_d, ax_h):
            ax.axvspan(seg["t_start"], seg["t_end"], color=colour, alpha=0.45, lw=0)
    estimate = np.asarray(report.get("estimate") or [], dtype=float)
    if estimate.size:
        estimate = estimate.reshape(-1, 3)
        ax_d.plot(
            estimate[:, 0], estimate[:, 1], ".", ms=2, color="#444444", label="robot's estimate"
        )
        ax_h.plot(estimate[:, 0], np.degrees(estimate[:, 2]), ".", ms=2, color="#444444")
    window = ground_window(report)
    if window is not None:
        ax_h.set_xlim(*window)
    ax_d.set_ylabel("distance to target [m]")
    ax_h.set_ylabel("heading error [deg]")
    ax_h.set_xlabel("mission time [s]")
    used = [a for a in ACTION_COLOURS if any(s["action"] == a for s in report.get("actions", []))]
    handles = [Patch(color=ACTION_COLOURS[a], alpha=0.6, label=a) for a in used]
    ax_d.legend(
        handles=handles + ax_d.get_legend_handles_labels()[0], loc="upper right", fontsize=8, ncol=2
    )
    title = f"{report.get('scenario')} seed {report.get('seed')} - {report.get('planner')}"
    title += (
        " - success" if report.get("success") else f" - failed ({report.get('failure_reason')})"
    )
    ax_d.set_title(title)
    for ax in (ax_d, ax_h):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_trajectory(report: dict, path: Path) -> Path:
    """Robot path in the target's frame, heading arrows, colour by time (the paper's Fig. 6)."""
    traj = _trajectory_arrays(report)
    window = ground_window(report, margin_s=0.0)
    if window is not None and len(traj):
        traj = traj[(traj[:, 0] >= window[0]) & (traj[:, 0] <= window[1])]
    fig, ax = plt.subplots(figsize=(6.5, 6))
    ax.add_patch(
        Rectangle((-0.107, -0.086), 0.214, 0.172, color="#8c564b", alpha=0.6, label="target case")
    )
    if len(traj):
        t, x, y, yaw = traj.T
        sc = ax.scatter(x, y, c=t, cmap="viridis", s=6)
        step = max(1, len(traj) // 25)
        ax.quiver(
            x[::step],
            y[::step],
            np.cos(yaw[::step]),
            np.sin(yaw[::step]),
            t[::step],
            cmap="viridis",
            scale=18,
            width=0.004,
        )
        fig.colorbar(sc, ax=ax, label="mission time [s]")
        span = max(0.6, float(np.max(np.abs(np.r_[x, y]))) + 0.2)
        ax.set_xlim(-span, span)
        ax.set_ylim(-span, span)
    ax.set_aspect("equal")
    ax.set_xlabel("x in target frame [m]")
    ax.set_ylabel("y in target frame [m]")
    ax.set_title("Robot trajectory relative to the target (ground phases)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
