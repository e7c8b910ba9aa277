"""Mission pictures in the style of the paper: Fig. 5 (timeline) and Fig. 6 (trajectory).

Both read only the mission report dict, so they can be redrawn from a saved report.json
(`spibot plot RUN_DIR`).

- `timeline.png`: distance and heading error to the target against mission time, ground
  truth (line) and the robot's own estimate (dots), on bands coloured by the robot's action;
  the time axis spans the ground phases with 3 s either side.
- `trajectory.png`: where the robot walked, in the target's frame, while it was on the
  ground and acting (the planner's ground actions). The airborne parts - hanging under the
  drone before touchdown, lifted and swung between attempts, carried up after the grasp -
  are left out; each attempt is its own track, from touchdown (triangle) to its end (star:
  grasp confirmed, cross: retry or time out).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import PathCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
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
CASE_HALF_SIZE_M = (0.107, 0.086)  # the Pelican case's footprint, drawn at the origin
TIMELINE_MARGIN_S = 3.0


def _trajectory_arrays(report: dict) -> np.ndarray:
    traj = np.asarray(report.get("trajectory") or [], dtype=float)
    return traj.reshape(-1, 4) if traj.size else np.zeros((0, 4))


def ground_window(report: dict, margin_s: float = TIMELINE_MARGIN_S) -> tuple[float, float] | None:
    """From the first ground-phase action to the last one (the span Fig. 5 shows)."""
    segs = [a for a in report.get("actions", []) if a["action"] in GROUND_ACTIONS + ("retry",)]
    if not segs:
        return None
    return segs[0]["t_start"] - margin_s, segs[-1]["t_end"] + margin_s


def ground_stretches(report: dict) -> list[tuple[int, float, float, str]]:
    """(attempt, t_start, t_end, last action) of each unbroken run of ground actions."""
    stretches: list[list] = []
    for seg in report.get("actions", []):
        if seg["action"] not in GROUND_ACTIONS:
            continue
        last = stretches[-1] if stretches else None
        if last and last[0] == seg["attempt"] and abs(seg["t_start"] - last[2]) < 1e-6:
            last[2], last[3] = seg["t_end"], seg["action"]
        else:
            stretches.append([seg["attempt"], seg["t_start"], seg["t_end"], seg["action"]])
    return [(int(a), float(t0), float(t1), str(act)) for a, t0, t1, act in stretches]


def mission_title(report: dict) -> str:
    """ "grass seed 4, affordance: success in 2 attempts" (or the failure reason)."""
    head = f"{report.get('scenario')} seed {report.get('seed')}, {report.get('planner')}"
    attempts = report.get("attempts")
    tries = f" in {attempts} attempt{'s' if attempts != 1 else ''}" if attempts else ""
    if report.get("success"):
        return f"{head}: success{tries}"
    return f"{head}: failed{tries} ({report.get('failure_reason')})"


def _timeline_curves(report: dict, ax_d: Axes, ax_h: Axes) -> None:
    traj = _trajectory_arrays(report)
    if len(traj):
        t, x, y, yaw = traj.T
        # Heading error: bearing of the target seen from the robot, minus the robot's yaw.
        bearing_to_target = np.arctan2(-y, -x)
        heading_error = np.degrees(np.angle(np.exp(1j * (bearing_to_target - yaw))))
        ax_d.plot(t, np.hypot(x, y), color="black", lw=1.4, label="ground truth")
        ax_h.plot(t, heading_error, color="black", lw=1.4)
    estimate = np.asarray(report.get("estimate") or [], dtype=float)
    if estimate.size:
        estimate = estimate.reshape(-1, 3)
        ax_d.plot(
            estimate[:, 0], estimate[:, 1], ".", ms=2, color="#444444", label="robot's estimate"
        )
        ax_h.plot(estimate[:, 0], np.degrees(estimate[:, 2]), ".", ms=2, color="#444444")


def _label_airborne_gaps(report: dict, ax: Axes) -> None:
    """Write "off the ground between attempts" over the idle bands separating two attempts."""
    stretches = ground_stretches(report)
    for (a0, _, end, _), (a1, start, _, _) in zip(stretches, stretches[1:], strict=False):
        if a1 != a0:
            ax.text(
                (end + start) / 2,
                0.9,
                "off the ground between attempts\n(lifted, moved, lowered)",
                ha="center",
                va="top",
                fontsize=8,
                color="#555555",
                transform=ax.get_xaxis_transform(),
            )


def timeline_figure(report: dict) -> Figure:
    """Distance and heading error to the target vs time, with bands coloured by action."""
    fig, (ax_d, ax_h) = plt.subplots(2, 1, sharex=True, figsize=(10, 5.5))
    _timeline_curves(report, ax_d, ax_h)
    for seg in report.get("actions", []):
        colour = ACTION_COLOURS.get(seg["action"], "#cccccc")
        for ax in (ax_d, ax_h):
            ax.axvspan(seg["t_start"], seg["t_end"], color=colour, alpha=0.45, lw=0)
    _label_airborne_gaps(report, ax_d)
    window = ground_window(report)
    xlabel = "mission time [s]"
    if window is not None:
        ax_h.set_xlim(*window)
        xlabel += f" (the ground phases, {TIMELINE_MARGIN_S:g} s either side)"
    ax_d.set_ylabel("distance to target [m]")
    ax_h.set_ylabel("heading error [deg]")
    ax_h.set_xlabel(xlabel)
    used = [a for a in ACTION_COLOURS if any(s["action"] == a for s in report.get("actions", []))]
    handles = [Patch(color=ACTION_COLOURS[a], alpha=0.6, label=a) for a in used]
    ax_d.legend(
        handles=handles + ax_d.get_legend_handles_labels()[0], loc="upper right", fontsize=8, ncol=2
    )
    ax_d.set_title(
        "Distance and heading error to the target, on bands of the robot's action\n"
        + mission_title(report),
        fontsize=11,
    )
    for ax in (ax_d, ax_h):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


ATTEMPT_COLOURS = ("#d62728", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2")


def _draw_stretch(
    ax: Axes, rows: np.ndarray, attempt: int, label: str, last_action: str, norm: Normalize
) -> PathCollection:
    """One attempt's ground track: line, dots by time, heading arrows, start and end marks."""
    t, x, y, yaw = rows.T
    colour = ATTEMPT_COLOURS[(attempt - 1) % len(ATTEMPT_COLOURS)]
    ax.plot(x, y, color=colour, lw=1.0, alpha=0.8, zorder=1)
    dots = ax.scatter(x, y, c=t, cmap="viridis", norm=norm, s=6, zorder=2)
    step = max(1, len(rows) // 25)
    ax.quiver(
        x[::step],
        y[::step],
        np.cos(yaw[::step]),
        np.sin(yaw[::step]),
        t[::step],
        cmap="viridis",
        norm=norm,
        scale=18,
        width=0.004,
        zorder=3,
    )
    ax.plot(x[0], y[0], "^", ms=9, mfc=colour, mec="black", zorder=4, label=label)
    end = "*" if last_action == "grasping" else "X"
    ax.plot(x[-1], y[-1], end, ms=12, mfc=colour, mec="black", zorder=4)
    return dots


@dataclass(frozen=True)
class GroundTrack:
    """The trajectory samples of one unbroken run of ground actions of one attempt."""

    attempt: int
    t_start: float
    t_end: float
    last_action: str
    rows: np.ndarray  # [t, x, y, yaw] in the target's frame

    @property
    def label(self) -> str:
        return f"attempt {self.attempt}: {self.t_start:.1f}-{self.t_end:.1f} s"


def ground_tracks(report: dict) -> list[GroundTrack]:
    """The robot's ground tracks (airborne samples left out), in time order."""
    traj = _trajectory_arrays(report)
    tracks = []
    for attempt, t0, t1, last in ground_stretches(report):
        rows = traj[(traj[:, 0] >= t0) & (traj[:, 0] <= t1)]
        if len(rows):
            tracks.append(GroundTrack(attempt, t0, t1, last, rows))
    return tracks


def trajectory_figure(report: dict) -> Figure:
    """Robot path in the target's frame while on the ground, one track per attempt (Fig. 6)."""
    tracks = ground_tracks(report)
    fig, ax = plt.subplots(figsize=(6.8, 6.2))
    hx, hy = CASE_HALF_SIZE_M
    ax.add_patch(
        Rectangle((-hx, -hy), 2 * hx, 2 * hy, color="#8c564b", alpha=0.6, label="target case")
    )
    if tracks:
        times = np.concatenate([track.rows[:, 0] for track in tracks])
        norm = plt.Normalize(float(times.min()), float(times.max()))
        for track in tracks:
            dots = _draw_stretch(
                ax, track.rows, track.attempt, track.label, track.last_action, norm
            )
        fig.colorbar(dots, ax=ax, label="mission time [s]")
        xy = np.concatenate([track.rows[:, 1:3] for track in tracks])
        span = max(0.6, float(np.max(np.abs(xy))) + 0.2)
        ax.set_xlim(-span, span)
        ax.set_ylim(-span, span)
    else:
        ax.text(
            0.5, 0.6, "the robot never acted on the ground", ha="center", transform=ax.transAxes
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x in target frame [m]")
    ax.set_ylabel("y in target frame [m]")
    ax.set_title(
        "Robot path on the ground, in the target's frame\n"
        "(touchdown ▲ to grasp ★, or ✕ retry / time out; airborne parts left out)\n"
        + mission_title(report),
        fontsize=10,
    )
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return fig


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_trajectory(report: dict, path: Path) -> Path:
    """trajectory.png (see trajectory_figure)."""
    return _save(trajectory_figure(report), path)


def plot_timeline(report: dict, path: Path) -> Path:
    """timeline.png (see timeline_figure)."""
    return _save(timeline_figure(report), path)
