"""`spibot tune`: search the selection parameters, write the winner as a --config file.

Writes into --out: tune.json (settings, every candidate, the best, the held-out comparison),
winner.yaml (a `selection:` section that `--config` accepts), summary.md and tune.png (score
per candidate). The search itself is spibot.experiments.tuning.
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from spibot.config import load_model


def _summary_md(result: dict) -> str:
    s, best, default, hold = (
        result["settings"],
        result["best"],
        result["defaults_on_training_seeds"],
        result["holdout"],
    )
    feasible = sum(c["feasible"] for c in result["candidates"])

    def fmt(x: float | None, spec: str = ".1f") -> str:
        return "-" if x is None else format(x, spec)

    ps, pg = hold["paired_success"], hold["paired_ground_time_diff_s"]
    verdict = "beat" if hold["tuned_beats_defaults"] else "did not beat"
    if s.get("best_is_defaults"):
        verdict += " (no candidate scored better than the defaults on the training seeds)"
    return "\n".join(
        [
            f"# spibot tune: suite {s['suite']}, planner {s['planner']}",
            "",
            f"{len(result['candidates'])} candidates ({feasible} within the precedence "
            f"specification), {s['n']} training missions each (seeds {s['train_seeds'][0]}-"
            f"{s['train_seeds'][1]}); score = {s['score']}.",
            "",
            "| | training success | training median ground s | held-out success | "
            "held-out median ground s |",
            "| --- | --- | --- | --- | --- |",
            f"| defaults | {fmt(default['success_rate'], '.0%')} | "
            f"{fmt(default['median_ground_s'])} | {fmt(hold['defaults']['success_rate'], '.0%')}"
            f" | {fmt(hold['defaults']['median_ground_s'])} |",
            f"| best | {fmt(best['success_rate'], '.0%')} | {fmt(best['median_ground_s'])} | "
            f"{fmt(hold['tuned']['success_rate'], '.0%')} | "
            f"{fmt(hold['tuned']['median_ground_s'])} |",
            "",
            f"On {ps['n_pairs']} held-out seeds the tuned parameters **{verdict}** the defaults: "
            f"success only-tuned {ps['only_a']} / only-defaults {ps['only_b']} (McNemar exact "
            f"p = {ps['mcnemar_p']:.3g}); ground time tuned - defaults median "
            f"{fmt(pg['median_diff'], '.2f')} s over {pg['n_pairs']} seeds both retrieved "
            f"(sign test p = {pg['sign_test_p']:.3g}).",
            "",
        ]
    )


def _plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cands = [c for c in result["candidates"] if c["feasible"]]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    if cands:
        ax.plot(
            [c["index"] for c in cands],
            [c["median_ground_s"] or 60.0 for c in cands],
            "o",
            label="candidate: median ground s",
        )
        ax2 = ax.twinx()
        ax2.plot(
            [c["index"] for c in cands],
            [c["success_rate"] for c in cands],
            "s",
            color="tab:green",
            alpha=0.6,
            label="candidate: success",
        )
        ax2.set_ylabel("success rate")
        ax2.set_ylim(0, 1.05)
    default = result["defaults_on_training_seeds"]
    if default["median_ground_s"] is not None:
        ax.axhline(default["median_ground_s"], color="grey", ls="--", label="defaults")
    ax.set_xlabel("candidate")
    ax.set_ylabel("median ground time, s")
    ax.set_title("spibot tune: training missions per candidate")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_tune_command(
    suite: str,
    n: int,
    budget: int,
    planner: str,
    workers: int,
    seed: int,
    holdout_n: int | None,
    out: Path,
    config_path: Path | None = None,
    mission_fn: str | None = None,
    backend: str = "local",
    address: str | None = None,
) -> dict:
    from spibot.experiments.campaign import REAL_MISSION, load_suite
    from spibot.experiments.mission import MissionConfig
    from spibot.experiments.tuning import tune

    suite_model = load_suite(suite)
    base = load_model(MissionConfig, config_path) if config_path is not None else None
    console = Console()
    columns = (
        TextColumn("tune"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("best score {task.fields[best]}"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console) as progress:
        task = progress.add_task("tune", total=budget, best="-")
        best: list[float] = []

        def on_candidate(c) -> None:
            best.append(c.score)
            progress.update(task, advance=1, best=f"{min(best):.1f}")

        result = tune(
            suite_model,
            n,
            budget,
            planner=planner,
            seed=seed,
            holdout_n=holdout_n,
            workers=workers,
            base_config=base,
            mission_fn=mission_fn or REAL_MISSION,
            backend=backend,
            address=address,
            on_candidate=on_candidate,
        ).to_dict()
    out.mkdir(parents=True, exist_ok=True)
    (out / "tune.json").write_text(json.dumps(result, indent=2, allow_nan=False, default=str))
    winner = {"selection": result["best"]["params"]}
    header = (
        "# spibot tune's best selection parameters (tune.json has how they were found).\n"
        "# Use: spibot mission --config winner.yaml (or campaign/sitl --config).\n"
    )
    (out / "winner.yaml").write_text(header + yaml.safe_dump(winner, sort_keys=True))
    summary = _summary_md(result)
    (out / "summary.md").write_text(summary)
    _plot(result, out / "tune.png")
    console.print(summary)
    console.print(f"wrote {out}/tune.json, winner.yaml, summary.md, tune.png")
    return result
