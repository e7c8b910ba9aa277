"""Campaign figures: ground-time distributions, success by terrain and planner, oracle ratios.

Matplotlib with the Agg backend (headless); each function takes summary/rows and a path.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PLANNER_COLOURS = {"affordance": "#4e79a7", "fsm": "#f28e2b", "bt": "#59a14f"}


def _colour(planner: str) -> str:
    return PLANNER_COLOURS.get(planner, "#888888")


def _box_strip(ax, groups: dict[str, list[float]], ylabel: str, jitter_seed: int = 0) -> None:
    names = list(groups)
    data = [groups[p] for p in names]
    positions = np.arange(1, len(names) + 1)
    if any(len(d) for d in data):
        ax.boxplot(
            [d if d else [np.nan] for d in data],
            positions=positions,
            widths=0.5,
            showfliers=False,
        )
    rng = np.random.default_rng(jitter_seed)  # fixed jitter: same data, same picture
    for pos, name, values in zip(positions, names, data, strict=True):  # points over boxes
        xs = pos + rng.uniform(-0.15, 0.15, size=len(values))
        ax.scatter(xs, values, s=14, alpha=0.7, color=_colour(name), zorder=3)
    ax.set_xticks(positions, [f"{name}\nn={len(groups[name])}" for name in names])
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)


def plot_ground_times(rows: list[dict], path: Path) -> Path:
    """Ground time of successful missions per planner (box + points), and ratio to the oracle."""
    seen = {r["planner"] for r in rows}
    planners = [p for p in PLANNER_COLOURS if p in seen] + sorted(seen - set(PLANNER_COLOURS))
    times = {
        p: [r["ground_time_s"] for r in rows if r["planner"] == p and r["success"]]
        for p in planners
    }
    ratios = {
        p: [r["oracle_ratio"] for r in rows if r["planner"] == p and r["oracle_ratio"] is not None]
        for p in planners
    }
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    _box_strip(axes[0], times, "ground time of successful missions (s)")
    axes[0].set_title("Ground time (StartMission -> grasp confirmed)")
    _box_strip(axes[1], ratios, "ground time / oracle bound")
    axes[1].axhline(1.0, color="k", lw=0.8, ls="--")
    axes[1].set_title("Ratio to the physical limit (turn, walk, grasp)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_success(summary: dict, path: Path) -> Path:
    """Success rate with Wilson 95 % intervals, by suite entry (terrain) and planner."""
    by = summary["by_scenario"]
    planners = list(by)
    labels = sorted({label for p in planners for label in by[p]})
    width = 0.8 / max(1, len(planners))
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(max(5.0, 1.6 * len(labels) + 2), 4))
    for k, p in enumerate(planners):
        rates, lo, hi = [], [], []
        for label in labels:
            g = by[p].get(label)
            rate = g["success_rate"] if g else np.nan
            ci = g["success_ci95"] if g else [np.nan, np.nan]
            rates.append(rate)
            lo.append(rate - ci[0])  # >= 0: wilson_ci returns exact 0 / 1 at the ends
            hi.append(ci[1] - rate)
        ax.bar(
            x + (k - (len(planners) - 1) / 2) * width,
            rates,
            width,
            yerr=[lo, hi],
            capsize=3,
            color=_colour(p),
            label=f"{p} ({summary['planners'][p]['success_rate']:.0%} overall)",
        )
    ax.set_xticks(x, labels)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (ground truth), Wilson 95 % CI")
    ax.set_title(f"Success by terrain and planner - suite {summary['suite']}, n={summary['n']}")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_campaign(summary: dict, rows: list[dict], out_dir: Path) -> list[Path]:
    """All campaign figures into out_dir."""
    out_dir = Path(out_dir)
    return [
        plot_ground_times(rows, out_dir / "ground_times.png"),
        plot_success(summary, out_dir / "success.png"),
    ]
