"""`spibot campaign` and `spibot bench`: run a suite with a progress bar, write the results.

campaign writes into --out: summary.json (aggregates; machine timing apart under "timing"),
missions.jsonl (one row per mission, sorted by planner and seed), summary.md (the tables
printed on the terminal), ground_times.png / success.png, and campaign.json (what campaign
it is). While it runs, rows go to missions.partial.jsonl as they finish; `--resume` continues
an interrupted campaign from there without rerunning a finished mission
(spibot.experiments.campaign_store).
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from spibot.config import ConfigError, load_model
from spibot.logs.mcap_log import strict_json_text

if TYPE_CHECKING:
    from spibot.experiments.campaign import MissionJob
    from spibot.experiments.campaign_store import CampaignStore


def _fmt(x: float | None, spec: str = ".1f") -> str:
    return "-" if x is None else format(x, spec)


def planner_table(summary: dict) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the per-planner table (shared by the terminal and summary.md)."""
    head = ["planner", "n", "success [95% CI]", "ground s med/p90", "/oracle", "retries", "sw/s"]
    head.append("false claims")
    rows = []
    for name, p in summary["planners"].items():
        lo, hi = p["success_ci95"]
        g = p["ground_time_s"]
        rows.append(
            [
                name,
                str(p["n"]),
                f"{p['success_rate']:.0%} [{lo:.0%}-{hi:.0%}]",
                f"{_fmt(g['median'])}/{_fmt(g['p90'])}",
                _fmt(p["oracle"]["median_ratio"], ".2f"),
                _fmt(p["retries_per_mission"], ".2f"),
                _fmt(p["action_switches_per_s"], ".2f"),
                str(p["claimed_vs_true"]["claimed_but_false"]),
            ]
        )
    return head, rows


def failure_table(summary: dict) -> tuple[list[str], list[list[str]]]:
    head = ["planner", "failure reason", "count"]
    rows = [
        [name, reason, str(count)]
        for name, p in summary["planners"].items()
        for reason, count in p["failures"].items()
    ]
    return head, rows


def retry_table(summary: dict) -> tuple[list[str], list[list[str]]]:
    head = ["planner", "retry reason (all attempts)", "count"]
    rows = [
        [name, reason, str(count)]
        for name, p in summary["planners"].items()
        for reason, count in p.get("retry_reasons", {}).items()
    ]
    return head, rows


def scenario_table(summary: dict) -> tuple[list[str], list[list[str]]]:
    head = ["planner", "entry", "n", "success [95% CI]", "ground s median"]
    rows = []
    for planner, entries in summary["by_scenario"].items():
        for label, g in entries.items():
            lo, hi = g["success_ci95"]
            rows.append(
                [
                    planner,
                    label,
                    str(g["n"]),
                    f"{g['success_rate']:.0%} [{lo:.0%}-{hi:.0%}]",
                    _fmt(g["ground_time_s"]["median"]),
                ]
            )
    return head, rows


def paired_table(summary: dict) -> tuple[list[str], list[list[str]]]:
    head = ["A vs B", "pairs", "both/A/B/none", "McNemar p", "A-B s med", "95% CI", "sign p"]
    rows = []
    for pair, d in summary["paired"].items():
        s, g = d["success"], d["ground_time_diff_s"]
        ci = g["median_diff_ci95"]
        rows.append(
            [
                pair,
                str(s["n_pairs"]),
                f"{s['both']}/{s['only_a']}/{s['only_b']}/{s['neither']}",
                f"{s['mcnemar_p']:.3f}",
                _fmt(g["median_diff"], "+.2f"),
                "-" if ci is None else f"[{ci[0]:+.2f}, {ci[1]:+.2f}]",
                f"{g['sign_test_p']:.3f}",
            ]
        )
    return head, rows


def _fault_section(summary: dict) -> list[str]:
    if not summary.get("faults"):
        return []
    return [
        "## Faults (docs/faults.md)",
        "",
        "Success, safe abort and unsafe are ground truth (unsafe: a false success claim, the "
        "case dropped from > 0.3 m, the robot dropped, the wire above the winch's stall "
        "tension for > 0.5 s, or a mission that did not end); detected: missions whose armed "
        "fault either program reported (latency from its onset).",
        "",
        _markdown(*fault_table(summary)),
        "",
    ]


def _markdown(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _rich(title: str, head: list[str], rows: list[list[str]]) -> Table:
    table = Table(title=title, title_justify="left")
    for h in head:
        table.add_column(h, overflow="fold")
    for r in rows:
        table.add_row(*r)
    return table


def fault_table(summary: dict) -> tuple[list[str], list[list[str]]]:
    """One row per fault type of a faults campaign (summary `faults`)."""
    head = [
        "fault type",
        "goal",
        "n",
        "success",
        "safe abort",
        "unsafe",
        "detected",
        "detection latency (median / max s)",
        "unsafe reasons",
    ]
    rows = []
    for name, f in summary.get("faults", {}).items():
        goal = {True: "survive", False: "safe abort", None: "-"}[f["tolerated"]]
        detected = "-" if f["detected_rate"] is None else f"{100 * f['detected_rate']:.0f} %"
        lat_med, lat_max = f["detection_latency_s_median"], f["detection_latency_s_max"]
        latency = "-" if lat_med is None else f"{lat_med:.2f} / {lat_max:.2f}"
        reasons = ", ".join(f"{k} {v}" for k, v in f["unsafe_reasons"].items()) or "-"
        rows.append(
            [
                name,
                goal,
                str(f["n"]),
                f"{100 * f['success_rate']:.0f} %",
                f"{100 * f['safe_abort_rate']:.0f} %",
                str(f["unsafe"]),
                detected,
                latency,
                reasons,
            ]
        )
    return head, rows


def summary_markdown(summary: dict) -> str:
    t = summary["timing"]
    parts = [
        f"# Campaign: suite {summary['suite']}",
        "",
        f"{summary['suite_description']}",
        "",
        f"n = {summary['n']} missions per "
        f"{'fault type and ' if summary.get('faults') else ''}planner, seeds {summary['seeds'][0]}-"
        f"{summary['seeds'][1]}; entries: {', '.join(summary['entries'])}. Success is "
        "simulation ground truth; ground time is StartMission to grasp confirmed of the "
        "successful attempt; the oracle is turn + straight walk at the gait's top speeds + "
        "grasp time from where that attempt started.",
        "",
        "## Per planner",
        "",
        _markdown(*planner_table(summary)),
        "",
        *_fault_section(summary),
        "## Failures (ground truth) by reason",
        "",
        _markdown(*failure_table(summary)),
        "",
        "## Why landings were abandoned (retry reasons over all attempts)",
        "",
        _markdown(*retry_table(summary)),
        "",
        "## Per suite entry",
        "",
        _markdown(*scenario_table(summary)),
    ]
    if summary["paired"]:
        parts += [
            "",
            "## Paired comparisons (same seeds, same worlds)",
            "",
            "Success: both / only A / only B / neither solved, exact McNemar p. Ground time: "
            "median of A - B over the seeds both solved (negative = A faster), sign-test 95 % "
            "CI (needs >= 6 pairs) and exact sign-test p.",
            "",
            _markdown(*paired_table(summary)),
        ]
    parts += [
        "",
        f"Timing (this machine, not part of the results): backend {t['backend']}, "
        f"{t['workers']} workers, {t['campaign_wall_s']} s wall, "
        f"{t['missions_per_minute']} missions/min, sim real-time factor per core "
        f"{t['sim_rtf_per_core']}.",
        "",
    ]
    return "\n".join(parts)


def _write_results(summary: dict, rows: list[dict], out: Path) -> list[Path]:
    """summary.json, summary.md and the plots (rows: full or summary rows)."""
    from spibot.experiments.campaign_plots import plot_campaign

    (out / "summary.json").write_text(strict_json_text(summary, indent=1))
    (out / "summary.md").write_text(summary_markdown(summary))
    plots = plot_campaign(summary, rows, out)
    return [out / "summary.json", out / "summary.md", *plots]


def write_campaign(summary: dict, rows: list[dict], out: Path) -> list[Path]:
    """All result files of a campaign held in memory (rows sorted by planner and seed)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "missions.jsonl", "w", encoding="utf-8") as fh:
        for row in rows:
            fh.write(strict_json_text(row) + "\n")
    return [out / "missions.jsonl", *_write_results(summary, rows, out)]


class _CampaignProgress:
    """The progress bar, and plain progress lines off a terminal.

    Off a terminal (nohup, CI, a cluster job) rich draws no bar, so a line every ~5 % is
    printed. A resumed campaign starts the bar at the missions already done.
    """

    def __init__(self, console: Console, title: str, total: int, done: list[dict]) -> None:
        self.console = console
        self.total = total
        self.ok = sum(bool(r["success"]) for r in done)
        self.done = len(done)
        self.every = max(1, total // 20)
        self.t0 = time.perf_counter()
        self.progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("ok {task.fields[ok]}"),
            TimeElapsedColumn(),
            console=console,
        )
        self.task = self.progress.add_task(title, total=total, completed=self.done, ok=self.ok)

    def __enter__(self) -> _CampaignProgress:
        self.progress.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.__exit__(None, None, None)

    def on_result(self, row: dict) -> None:
        self.ok += int(row["success"])
        self.done += 1
        self.progress.update(self.task, advance=1, ok=self.ok)
        if not self.console.is_terminal and (
            self.done % self.every == 0 or self.done == self.total
        ):
            self.console.print(
                f"{self.done}/{self.total} missions done, {self.ok} retrieved, "
                f"{time.perf_counter() - self.t0:.0f} s"
            )


def _print_summary(console: Console, summary: dict) -> None:
    console.print(_rich("Per planner", *planner_table(summary)))
    console.print(_rich("Failures by reason", *failure_table(summary)))
    console.print(_rich("Per suite entry", *scenario_table(summary)))
    if summary["paired"]:
        console.print(
            _rich("Paired, same seeds (A-B over seeds both solved)", *paired_table(summary))
        )
    errors = sum(p["errors"] for p in summary["planners"].values())
    if errors:
        console.print(f"[red]{errors} missions raised an error; see 'error' in missions.jsonl[/]")


def _run_stored(
    store: CampaignStore,
    jobs: Iterable[MissionJob],
    backend: str,
    workers: int,
    address: str | None,
    progress: _CampaignProgress,
) -> float:
    """Run the jobs not yet in the store, each row into it as it finishes; the wall time."""
    from spibot.experiments import campaign

    def on_result(row: dict) -> None:
        store.add(row)
        progress.on_result(row)

    wall0 = time.perf_counter()
    try:
        campaign.run_jobs(jobs, backend, workers, address, on_result, keep_rows=False)
    except campaign.CampaignError as error:
        raise ConfigError(str(error)) from None
    except KeyboardInterrupt:
        progress.console.print(
            f"interrupted: {len(store.rows)} missions kept in {store.partial_path}; "
            "run the same command with --resume to continue"
        )
        raise
    return time.perf_counter() - wall0


def run_campaign_command(
    suite: str,
    n: int | None,
    planner: str,
    workers: int,
    backend: str,
    address: str | None,
    seed_base: int,
    out: Path,
    config_path: Path | None = None,
    mission_fn: str | None = None,
    console: Console | None = None,
    resume: bool = False,
) -> dict:
    """Run a campaign with a progress bar, print the tables, write the files; the summary.

    `resume`: continue the campaign in `out` (same arguments) from its finished rows.
    """
    from spibot.experiments.campaign import (
        REAL_MISSION,
        CampaignError,
        campaign_summary,
        iter_jobs,
        load_suite,
        planners_for,
        timing,
    )
    from spibot.experiments.campaign_store import CampaignStore, campaign_identity
    from spibot.experiments.mission import MissionConfig

    console = console or Console()
    suite_model = load_suite(suite)
    base = load_model(MissionConfig, config_path) if config_path is not None else None
    fn = mission_fn or REAL_MISSION
    try:
        planners = planners_for(planner)
        n_missions = suite_model.default_n if n is None else n
        iter_jobs(suite_model, planners, n_missions, seed_base, base, fn)  # checks arguments
    except CampaignError as error:
        raise ConfigError(str(error)) from None
    identity = campaign_identity(suite_model, planners, n_missions, seed_base, base, fn)
    title = f"{suite_model.name} x {'/'.join(planners)} on {backend}[{workers}]"
    with CampaignStore(Path(out), identity, resume) as store:
        if store.note:
            console.print(store.note)
        jobs = iter_jobs(suite_model, planners, n_missions, seed_base, base, fn, store.done)
        total = len(planners) * suite_model.missions(n_missions)
        with _CampaignProgress(console, title, total, store.rows) as bar:
            wall = _run_stored(store, jobs, backend, workers, address, bar)
        rows_path = store.finish()
    summary = campaign_summary(suite_model, n_missions, seed_base, fn, store.rows)
    summary["timing"] = timing(store.rows, wall, backend, workers, resumed=store.resumed)
    _print_summary(console, summary)
    paths = [rows_path, *_write_results(summary, store.rows, Path(out))]
    console.print("wrote " + ", ".join(str(p) for p in paths))
    return summary


def run_bench_command(
    out: Path, rtf_runs: int = 3, throughput_missions: int = 6, console: Console | None = None
) -> dict:
    """Measure and print the benchmarks; writes bench.json into out."""
    from spibot.experiments.bench import run_bench

    console = console or Console()
    result = run_bench(
        out, rtf_runs=rtf_runs, throughput_missions=throughput_missions, log=console.print
    )
    return result
