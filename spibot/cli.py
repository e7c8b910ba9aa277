"""The `spibot` command line: thin wrappers over run_* functions in the package.

Every command imports its implementation lazily so `spibot --help` stays fast and one area's
import cost does not load the others. Errors the user can fix (bad arguments, bad config)
exit non-zero with a clear message, never a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from spibot.config import ConfigError
from spibot.core.planners import PLANNER_NAMES

app = typer.Typer(
    help="SPIBOT: drone-tethered hexapod gripper. Selection, simulation, missions, campaigns.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

ConfigOpt = Annotated[
    Path | None, typer.Option("--config", help="YAML file overriding default parameters.")
]


def _fail(message: str, code: int = 2) -> None:
    typer.secho(f"error: {message}", err=True, fg=typer.colors.RED)
    raise typer.Exit(code)


def _check_planner(name: str, allow_all: bool = False) -> None:
    allowed = PLANNER_NAMES + (("all",) if allow_all else ())
    if name not in allowed:
        _fail(f"--planner must be one of {', '.join(allowed)}, not {name!r}")


@app.command()
def select(
    state_json: Annotated[
        str,
        typer.Option(
            "--state-json",
            help='Mission state as JSON: {"mission_started", "landed", "heading_error_rad", '
            '"distance_m", "over_target", "unstable"}.',
        ),
    ],
    planner: Annotated[str, typer.Option(help="affordance | fsm | bt")] = "affordance",
    config: ConfigOpt = None,
) -> None:
    """Run one action-selection decision and print its full breakdown as JSON."""
    from spibot.commands.select import run_select

    _check_planner(planner)
    try:
        result = run_select(state_json, planner=planner, config_path=config)
    except ConfigError as error:
        _fail(str(error))
    typer.echo(json.dumps(result, indent=2))


@app.command("check-weights")
def check_weights(config: ConfigOpt = None) -> None:
    """Check the precedence specification over a dense state grid; non-zero exit on violations."""
    from spibot.commands.select import run_check_weights

    try:
        ok = run_check_weights(config_path=config)
    except ConfigError as error:
        _fail(str(error))
    raise typer.Exit(0 if ok else 1)


@app.command()
def sweep(
    out: Annotated[Path, typer.Option(help="Directory for sweep.png and sweep.json.")] = Path(
        "runs/sweep"
    ),
    config: ConfigOpt = None,
) -> None:
    """Plot which action wins across heading error and distance (landed, not over target)."""
    from spibot.commands.select import run_sweep

    try:
        run_sweep(out_dir=out, config_path=config)
    except ConfigError as error:
        _fail(str(error))


@app.command("export-model")
def export_model(
    scenario: Annotated[str, typer.Option(help="Scenario name, e.g. flat, pontoon, ship_deck.")],
    out: Annotated[Path, typer.Option(help="Scene XML file to write (assets beside it).")],
    seed: Annotated[int, typer.Option(help="Seed of the randomized world.")] = 0,
) -> None:
    """Write a complete MuJoCo scene that mujoco.MjModel.from_xml_path loads."""
    from spibot.sim.scene import export_scene

    try:
        path = export_scene(scenario, seed=seed, out=out)
    except ConfigError as error:
        _fail(str(error))
    typer.echo(str(path))


@app.command()
def walk(
    terrain: Annotated[str, typer.Option(help="Terrain / scenario name, e.g. flat.")] = "flat",
    v: Annotated[float, typer.Option("--v", help="Commanded forward speed, m/s.")] = 0.15,
    omega: Annotated[float, typer.Option("--omega", help="Commanded yaw rate, rad/s.")] = 0.0,
    seconds: Annotated[float, typer.Option(help="Duration of the walk, s.")] = 5.0,
    seed: Annotated[int, typer.Option(help="Seed.")] = 0,
    json_out: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Walk the simulated robot with the tripod gait and report what it achieved."""
    from spibot.commands.walk import run_walk

    try:
        result = run_walk(terrain=terrain, v=v, omega=omega, seconds=seconds, seed=seed)
    except ConfigError as error:
        _fail(str(error))
    if json_out:
        typer.echo(json.dumps(result))
    else:
        for key, value in result.items():
            typer.echo(f"{key:>20}: {value}")


@app.command()
def mission(
    scenario: Annotated[str, typer.Option(help="Scenario name (pontoon, grass, ...).")] = "pontoon",
    seed: Annotated[int, typer.Option(help="Seed: same seed, same mission.")] = 0,
    planner: Annotated[str, typer.Option(help="affordance | fsm | bt")] = "affordance",
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("runs/mission"),
    video: Annotated[bool, typer.Option(help="Also render mission.mp4 (slow).")] = False,
    config: ConfigOpt = None,
) -> None:
    """Run one full simulated retrieval mission and write its report, pictures and log."""
    from spibot.commands.mission import run_mission_command

    _check_planner(planner)
    try:
        run_mission_command(
            scenario=scenario, seed=seed, planner=planner, out=out, video=video, config_path=config
        )
    except ConfigError as error:
        _fail(str(error))


@app.command()
def demo(
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("runs/demo"),
    seed: Annotated[int, typer.Option(help="Seed.")] = 1,
) -> None:
    """The main job: one full retrieval mission on the pontoon, with report, pictures and log."""
    from spibot.commands.mission import run_demo

    run_demo(out=out, seed=seed)


@app.command()
def campaign(
    suite: Annotated[str, typer.Option(help="smoke | paper | hard | path/to/suite.yaml")] = "smoke",
    n: Annotated[
        int | None, typer.Option("--n", help="Missions per planner (default: the suite's).")
    ] = None,
    planner: Annotated[str, typer.Option(help="affordance | fsm | bt | all")] = "affordance",
    workers: Annotated[int, typer.Option(help="Parallel workers (processes or Ray tasks).")] = 1,
    backend: Annotated[str, typer.Option(help="local (process pool) | ray")] = "local",
    address: Annotated[
        str | None, typer.Option(help="Ray cluster address (default: start a local instance).")
    ] = None,
    seed_base: Annotated[int, typer.Option("--seed-base", help="Mission i uses seed S + i.")] = 0,
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("runs/campaign"),
    config: ConfigOpt = None,
) -> None:
    """Run N randomized missions per planner; write summary.json, summary.md and plots."""
    from spibot.commands.campaign import run_campaign_command

    _check_planner(planner, allow_all=True)
    if backend not in ("local", "ray"):
        _fail(f"--backend must be local or ray, not {backend!r}")
    if workers < 1:
        _fail("--workers must be at least 1")
    if n is not None and n < 1:
        _fail("--n must be at least 1")
    try:
        run_campaign_command(
            suite, n, planner, workers, backend, address, seed_base, out, config_path=config
        )
    except ConfigError as error:
        _fail(str(error))


@app.command()
def bench(
    out: Annotated[Path, typer.Option(help="Directory for bench.json.")] = Path("runs/bench"),
    rtf_runs: Annotated[int, typer.Option("--rtf-runs", help="Missions for the RTF median.")] = 3,
    throughput_missions: Annotated[
        int, typer.Option("--throughput-missions", help="Missions per worker count.")
    ] = 6,
) -> None:
    """Measure sim real-time factor, missions per minute, control tick and selection latency."""
    from spibot.commands.campaign import run_bench_command

    run_bench_command(out, rtf_runs=rtf_runs, throughput_missions=throughput_missions)


@app.command()
def robot(
    hardware_config: Annotated[
        Path | None, typer.Option("--hardware-config", help="YAML: ports, pins, servo ids.")
    ] = None,
    radio: Annotated[str, typer.Option(help="SiK radio serial port or pyserial URL.")] = (
        "/dev/ttyUSB1"
    ),
    planner: Annotated[str, typer.Option(help="affordance | fsm | bt")] = "affordance",
    log_dir: Annotated[Path, typer.Option(help="Directory for the MCAP logs.")] = Path("logs"),
    seconds: Annotated[
        float | None, typer.Option(help="Stop after this long (default: run until Ctrl-C).")
    ] = None,
    link_key: Annotated[
        Path | None,
        typer.Option(
            "--link-key",
            help="The 32-byte MAVLink signing key shared with the drone (spibot keygen); its "
            ".state file beside it keeps the signing timestamps across boots. Required.",
        ),
    ] = None,
) -> None:
    """Run the onboard robot loop on the real SPIBOT (Jetson): hardware devices, SiK radio."""
    from spibot.link.keys import KeyFileError
    from spibot.robot.onboard import run_onboard_hardware

    _check_planner(planner)
    if link_key is None:
        _fail("--link-key FILE is required: the link is signed (make one with spibot keygen)")
    try:
        stats = run_onboard_hardware(
            hardware_config, radio, planner, log_dir, seconds, key_path=link_key
        )
    except (ConfigError, KeyFileError) as error:
        _fail(str(error))
    except (OSError, ImportError) as error:
        _fail(f"cannot open the robot's devices: {error}")
    typer.echo(f"{stats.ticks} ticks, {stats.overruns} overruns, worst {stats.worst_tick_s:.4f} s")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
