"""`spibot plot RUN_DIR`: redraw a mission's timeline.png and trajectory.png from report.json."""

from __future__ import annotations

import json
from pathlib import Path

from spibot.config import ConfigError
from spibot.experiments.plots import plot_timeline, plot_trajectory


def load_report(run_dir: Path) -> dict:
    """RUN_DIR/report.json (or the report file itself); ConfigError when it cannot be read."""
    run_dir = Path(run_dir)
    path = run_dir if run_dir.is_file() else run_dir / "report.json"
    if not path.is_file():
        raise ConfigError(f"{run_dir}: no report.json there (a `spibot mission --out` directory?)")
    try:
        report = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ConfigError(f"{path}: not a readable report ({error})") from error
    if not isinstance(report, dict) or "actions" not in report:
        raise ConfigError(f"{path}: not a mission report (no 'actions')")
    return report


def run_plot_command(run_dir: Path, out: Path | None = None) -> list[Path]:
    """Write timeline.png and trajectory.png into `out` (default: beside the report)."""
    report = load_report(run_dir)
    run_dir = Path(run_dir)
    out = Path(out) if out is not None else (run_dir.parent if run_dir.is_file() else run_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [
        plot_timeline(report, out / "timeline.png"),
        plot_trajectory(report, out / "trajectory.png"),
    ]
