"""The `spibot` command line: thin wrappers over run_* functions in the package.

Every command imports its implementation lazily so `spibot --help` stays fast and one area's
import cost does not load the others. Errors the user can fix (bad arguments, bad config, key
or intruder files, an `--out` that cannot be written) are found before any work starts and
exit with code 2 and one `error:` message, never a traceback (spibot.commands.checks). Every
numeric option is finite and within a physical range, shown in `--help`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from spibot.commands.checks import (
    check_number,
    check_output_dir,
    check_output_file,
    range_text,
    strict_json,
)
from spibot.commands.hw import hw_app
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


MAX_SEED = 2**32 - 1  # numpy seeds any int >= 0; a bound keeps typos like 1e30 out
MAX_CAMPAIGN_MISSIONS = 100_000  # per planner: ~a week of CPU time, far beyond any campaign
WALK_MIN_S = 0.1  # at least a few 20 ms ticks after the stride ramp's share, or no speed
WALK_MAX_S = 600.0
ROBOT_MAX_S = 7 * 86400.0
MAX_LOG_EPOCH_S = 4102444800.0  # 2100-01-01: a Unix time in seconds, not in ms or ns
MAX_LIVE_SPEED = 1000.0


def _fail(message: str, code: int = 2) -> None:
    typer.secho(f"error: {message}", err=True, fg=typer.colors.RED)
    raise typer.Exit(code)


def _bounded(option: str, lo: float | None, hi: float | None, lo_open: bool) -> Callable:
    """A typer callback refusing non-finite or out-of-range values with one `error:` line.

    click's own ranges let NaN through (every comparison with NaN is false), hence this.
    """

    def callback(value: Any) -> Any:
        if value is None:
            return None
        try:
            return check_number(value, option, lo, hi, lo_open, integer=isinstance(value, int))
        except ConfigError as error:
            _fail(str(error))

    return callback


def _number(flag: str, help: str, lo: float | None, hi: float | None, lo_open: bool = False) -> Any:
    """A numeric option that must be finite and within [lo, hi] (or (lo, hi])."""
    return typer.Option(
        flag,
        help=f"{help} Range: {range_text(lo, hi, lo_open).removeprefix('in ')}.",
        callback=_bounded(flag, lo, hi, lo_open),
    )


def _seed_option(help: str = "Seed: same seed, same mission.") -> Any:
    return _number("--seed", help, 0, MAX_SEED)


LinkKeyOpt = Annotated[
    Path | None,
    typer.Option(
        "--link-key",
        help="The 32-byte MAVLink signing key file (spibot keygen) both ends of the simulated "
        "link use; its .state file beside it is updated. Default: a key made for the run.",
    ),
]


MAX_VIDEO_FPS = 60.0
MAX_LOG_TIME_S = 7 * 86400.0  # --from / --to: a week of mission time


def _video_fps_option() -> Any:
    return _number("--video-fps", "Frames per second of simulated time.", 1, MAX_VIDEO_FPS)


def _video_size_option() -> Any:
    return typer.Option(
        "--video-size", help="Frame size WIDTHxHEIGHT in pixels, both even (e.g. 1280x720)."
    )


def _video_settings(fps: float, size: str, view: str, view_option: str = "--video-view") -> Any:
    """The checked VideoSettings of the video options (ConfigError naming the option)."""
    from spibot.experiments.replay.views import VIEWS
    from spibot.experiments.video import VideoSettings, parse_video_size

    if view not in VIEWS:
        raise ConfigError(f"{view_option} must be one of {' | '.join(VIEWS)}, not {view!r}")
    width, height = parse_video_size(size)
    return VideoSettings(fps=fps, width=width, height=height, view=view)


FLIGHT_MODES = ("direct", "mavlink")  # MissionConfig.flight
PERCEPTION_MODES = ("model", "camera")  # MissionConfig.perception


def _check_backend(name: str) -> None:
    if name not in ("local", "ray"):
        _fail(f"--backend must be local or ray, not {name!r}")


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
        text = strict_json(result, "the decision", indent=2)
    except ConfigError as error:
        _fail(str(error))
    typer.echo(text)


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
        check_output_dir(out)
        run_sweep(out_dir=out, config_path=config)
    except ConfigError as error:
        _fail(str(error))


@app.command("export-model")
def export_model(
    scenario: Annotated[str, typer.Option(help="Scenario name, e.g. flat, pontoon, ship_deck.")],
    out: Annotated[
        Path, typer.Option(help="Scene XML file to write, or a directory (assets beside it).")
    ],
    seed: Annotated[int, _seed_option("Seed of the randomized world.")] = 0,
) -> None:
    """Write a complete MuJoCo scene that mujoco.MjModel.from_xml_path loads."""
    try:
        if out.suffix == ".xml":
            check_output_file(out)
        else:
            check_output_dir(out)
        from spibot.sim.scene import export_scene

        path = export_scene(scenario, seed=seed, out=out)
    except ConfigError as error:
        _fail(str(error))
    typer.echo(str(path))


@app.command()
def walk(
    terrain: Annotated[str, typer.Option(help="Terrain / scenario name, e.g. flat.")] = "flat",
    v: Annotated[
        float, _number("--v", "Commanded forward speed, m/s (the gait clips it).", -1.0, 1.0)
    ] = 0.15,
    omega: Annotated[
        float, _number("--omega", "Commanded yaw rate, rad/s (the gait clips it).", -5.0, 5.0)
    ] = 0.0,
    seconds: Annotated[
        float, _number("--seconds", "Duration of the walk, s.", WALK_MIN_S, WALK_MAX_S)
    ] = 5.0,
    seed: Annotated[int, _seed_option("Seed.")] = 0,
    json_out: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
    config: Annotated[
        Path | None, typer.Option("--config", help="YAML file overriding the gait parameters.")
    ] = None,
) -> None:
    """Walk the simulated robot with the tripod gait and report what it achieved."""
    from spibot.commands.walk import run_walk_command

    try:
        result = run_walk_command(terrain, v, omega, seconds, seed, config_path=config)
        text = strict_json(result, "the walk's result") if json_out else ""
    except ConfigError as error:
        _fail(str(error))
    if json_out:
        typer.echo(text)
    else:
        for key, value in result.items():
            typer.echo(f"{key:>20}: {value}")


@app.command()
def mission(
    scenario: Annotated[str, typer.Option(help="Scenario name (pontoon, grass, ...).")] = "pontoon",
    seed: Annotated[int, _seed_option()] = 0,
    planner: Annotated[str, typer.Option(help="affordance | fsm | bt")] = "affordance",
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("runs/mission"),
    video: Annotated[
        bool,
        typer.Option(help="Also render mission.mp4 (drone camera | side view, captioned)."),
    ] = False,
    video_fps: Annotated[float, _video_fps_option()] = 15.0,
    video_size: Annotated[str, _video_size_option()] = "640x360",
    video_view: Annotated[
        str, typer.Option("--video-view", help="What mission.mp4 shows: both | drone | side.")
    ] = "both",
    config: ConfigOpt = None,
    link_key: LinkKeyOpt = None,
    intruder: Annotated[
        Path | None,
        typer.Option(
            "--intruder",
            help='A third radio on the channel: JSON lines {"t": s, "to": "robot"|"drone", '
            '"hex": "<raw bytes>"}, each injected into that side\'s receive stream at sim time t.',
        ),
    ] = None,
    log_epoch: Annotated[
        float | None,
        _number(
            "--log-epoch",
            "Log time of the mission's t = 0, Unix seconds (default: the config's log.epoch, "
            "else now); fixed, two runs of a seed log the same timestamps.",
            0,
            MAX_LOG_EPOCH_S,
        ),
    ] = None,
    live: Annotated[
        bool,
        typer.Option(
            "--live",
            help="Serve the log's topics on a Foxglove WebSocket while the mission runs, "
            "paced to --speed (Foxglove: Open connection, ws://127.0.0.1:PORT).",
        ),
    ] = False,
    live_port: Annotated[
        int, _number("--live-port", "Port of the --live WebSocket (0: any free port).", 0, 65535)
    ] = 8765,
    speed: Annotated[
        float,
        _number(
            "--speed",
            "With --live or --viewer: simulated seconds per wall second (pacing only: the "
            "mission and its report are the same).",
            0,
            MAX_LIVE_SPEED,
            lo_open=True,
        ),
    ] = 1.0,
    viewer: Annotated[
        bool,
        typer.Option("--viewer", help="Open MuJoCo's viewer on the mission (needs a display)."),
    ] = False,
    flight: Annotated[
        str | None,
        typer.Option(
            "--flight",
            help="How the drone flies: direct (sets the simulated autopilot's set-point) | "
            "mavlink (MavlinkFlight -> MAVLink 2 on UDP loopback -> vehicle emulator; "
            "docs/autopilot.md). Default: the config's `flight`, else direct.",
        ),
    ] = None,
    perception: Annotated[
        str | None,
        typer.Option(
            "--perception",
            help="Where the drone's target poses come from: model (noise model on ground "
            "truth, fast) | camera (AprilTags in rendered drone-camera frames). Default: the "
            "config's `perception`, else model.",
        ),
    ] = None,
) -> None:
    """Run one full simulated retrieval mission and write its report, pictures and log."""
    _check_planner(planner)
    if flight is not None and flight not in FLIGHT_MODES:
        _fail(f"--flight must be one of {', '.join(FLIGHT_MODES)}, not {flight!r}")
    if perception is not None and perception not in PERCEPTION_MODES:
        _fail(f"--perception must be one of {', '.join(PERCEPTION_MODES)}, not {perception!r}")
    from spibot.experiments.mission.live_view import LiveOptions, LiveViewError
    from spibot.link.intruder import IntruderFileError
    from spibot.link.keys import KeyFileError

    try:
        check_output_dir(out)
        settings = _video_settings(video_fps, video_size, video_view) if video else None
        from spibot.commands.mission import run_mission_command

        run_mission_command(
            scenario=scenario,
            seed=seed,
            planner=planner,
            out=out,
            video=settings or False,
            config_path=config,
            link_key=link_key,
            intruder=intruder,
            log_epoch=log_epoch,
            live=LiveOptions(serve=live, port=live_port, speed=speed, viewer=viewer),
            flight=flight,
            perception=perception,
        )
    except (ConfigError, KeyFileError, IntruderFileError, LiveViewError) as error:
        _fail(str(error))


@app.command()
def demo(
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("runs/demo"),
    seed: Annotated[int, _seed_option("Seed.")] = 1,
    link_key: LinkKeyOpt = None,
) -> None:
    """The main job: one full retrieval mission on the pontoon, with report, pictures and log."""
    from spibot.link.keys import KeyFileError

    try:
        check_output_dir(out)
        from spibot.commands.mission import run_demo

        run_demo(out=out, seed=seed, link_key=link_key)
    except (ConfigError, KeyFileError) as error:
        _fail(str(error))


@app.command()
def replay(
    log: Annotated[Path, typer.Argument(help="A mission's log.mcap (spibot mission --out DIR).")],
    video: Annotated[
        Path | None, typer.Option("--video", help="Re-render the mission into this .mp4 file.")
    ] = None,
    view: Annotated[str, typer.Option("--view", help="both | drone | side")] = "both",
    t_from: Annotated[
        float | None, _number("--from", "Start at this mission time, s.", 0, MAX_LOG_TIME_S)
    ] = None,
    t_to: Annotated[
        float | None, _number("--to", "Stop at this mission time, s.", 0, MAX_LOG_TIME_S)
    ] = None,
    video_fps: Annotated[float, _video_fps_option()] = 15.0,
    video_size: Annotated[str, _video_size_option()] = "640x360",
    viewer: Annotated[
        bool, typer.Option("--viewer", help="Play it in MuJoCo's viewer (needs a display).")
    ] = False,
) -> None:
    """Replay a logged mission from its /sim/state: re-render it to mp4, or open the viewer."""
    from spibot.commands.replay import run_replay_command

    try:
        if video is not None:
            check_output_file(video, "--video")
            if video.suffix.lower() != ".mp4":
                raise ConfigError(f"--video {video}: give a file name ending in .mp4")
        settings = _video_settings(video_fps, video_size, view, "--view")
        run_replay_command(log, video, settings, t_from, t_to, viewer=viewer)
    except ConfigError as error:
        _fail(str(error))


@app.command()
def plot(
    run_dir: Annotated[
        Path, typer.Argument(help="A mission's output directory (its report.json), or the file.")
    ],
    out: Annotated[
        Path | None, typer.Option(help="Directory for the pictures (default: beside the report).")
    ] = None,
) -> None:
    """Redraw a mission's timeline.png and trajectory.png from its report.json."""
    from spibot.commands.plot import run_plot_command

    try:
        if out is not None:
            check_output_dir(out)
        paths = run_plot_command(run_dir, out)
    except ConfigError as error:
        _fail(str(error))
    typer.echo("wrote " + ", ".join(str(p) for p in paths))


@app.command()
def campaign(
    suite: Annotated[
        str, typer.Option(help="smoke | paper | hard | faults | path/to/suite.yaml")
    ] = "smoke",
    n: Annotated[
        int | None,
        _number(
            "--n",
            "Missions per planner (per fault type in a faults suite; default: the suite's).",
            1,
            MAX_CAMPAIGN_MISSIONS,
        ),
    ] = None,
    planner: Annotated[str, typer.Option(help="affordance | fsm | bt | all")] = "affordance",
    workers: Annotated[
        int,
        _number(
            "--workers",
            "Parallel workers: processes, or the CPUs of a local Ray instance; with --address, "
            "the CPUs to keep busy (2 jobs queued per CPU, the cluster's own count if larger).",
            1,
            1024,
        ),
    ] = 1,
    backend: Annotated[str, typer.Option(help="local (process pool) | ray")] = "local",
    address: Annotated[
        str | None, typer.Option(help="Ray cluster address (default: start a local instance).")
    ] = None,
    seed_base: Annotated[
        int,
        _number("--seed-base", "Mission i uses seed S + i.", 0, MAX_SEED - MAX_CAMPAIGN_MISSIONS),
    ] = 0,
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("runs/campaign"),
    config: ConfigOpt = None,
    resume: Annotated[
        bool,
        typer.Option(
            "--resume",
            help="Continue the interrupted campaign in --out (same arguments) from its "
            "missions.partial.jsonl; finished missions are not run again.",
        ),
    ] = False,
) -> None:
    """Run N randomized missions per planner; write summary.json, summary.md and plots."""
    _check_planner(planner, allow_all=True)
    _check_backend(backend)
    try:
        check_output_dir(out)
        from spibot.commands.campaign import run_campaign_command

        run_campaign_command(
            suite,
            n,
            planner,
            workers,
            backend,
            address,
            seed_base,
            out,
            config_path=config,
            resume=resume,
        )
    except ConfigError as error:
        _fail(str(error))


@app.command()
def tune(
    suite: Annotated[str, typer.Option(help="paper | hard | smoke | path/to/suite.yaml")] = "paper",
    n: Annotated[
        int, _number("--n", "Training missions per candidate (same seeds for all).", 1, 10000)
    ] = 20,
    budget: Annotated[
        int, _number("--budget", "Candidates to try (CMA-ES asks them in generations).", 1, 10000)
    ] = 24,
    planner: Annotated[str, typer.Option(help="affordance | fsm | bt")] = "affordance",
    workers: Annotated[
        int, _number("--workers", "Parallel workers (processes, or Ray CPUs).", 1, 1024)
    ] = 1,
    backend: Annotated[str, typer.Option(help="local (process pool) | ray")] = "local",
    address: Annotated[
        str | None, typer.Option(help="Ray cluster address (default: start a local instance).")
    ] = None,
    seed: Annotated[int, _number("--seed", "The optimiser's seed.", 0, MAX_SEED)] = 0,
    holdout_n: Annotated[
        int | None,
        _number(
            "--holdout-n", "Held-out missions for the final comparison (default: --n).", 1, 10000
        ),
    ] = None,
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("runs/tune"),
    config: ConfigOpt = None,
    mission_fn: Annotated[
        str | None, typer.Option(hidden=True, help="module:function instead of real missions")
    ] = None,
) -> None:
    """Tune the selection parameters (CMA-ES; success first, then median ground time).

    Every candidate is checked against the precedence specification first (as check-weights);
    the best is compared with the defaults on held-out seeds and written as winner.yaml, a
    --config file.
    """
    _check_planner(planner)
    _check_backend(backend)
    try:
        check_output_dir(out)
        from spibot.commands.tune import run_tune_command

        run_tune_command(
            suite,
            n,
            budget,
            planner,
            workers,
            seed,
            holdout_n,
            out,
            config_path=config,
            mission_fn=mission_fn,
            backend=backend,
            address=address,
        )
    except ConfigError as error:
        _fail(str(error))


@app.command()
def bench(
    out: Annotated[Path, typer.Option(help="Directory for bench.json.")] = Path("runs/bench"),
    rtf_runs: Annotated[
        int, _number("--rtf-runs", "Missions for the RTF median (at least 3).", 3, 100)
    ] = 3,
    throughput_missions: Annotated[
        int, _number("--throughput-missions", "Missions per worker count.", 1, 1000)
    ] = 6,
) -> None:
    """Measure sim real-time factor, missions per minute, control tick and selection latency."""
    try:
        check_output_dir(out)
    except ConfigError as error:
        _fail(str(error))
    from spibot.commands.campaign import run_bench_command

    run_bench_command(out, rtf_runs=rtf_runs, throughput_missions=throughput_missions)


@app.command("calibrate-perception")
def calibrate_perception(
    n: Annotated[
        int,
        _number("--n", "Camera missions (sites pontoon, grass, coastal_mats in turn).", 1, 1000),
    ] = 6,
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("runs/perception"),
    seed_base: Annotated[
        int, _number("--seed-base", "Mission i uses seed S + i.", 0, MAX_SEED - 1000)
    ] = 1,
    config: ConfigOpt = None,
) -> None:
    """Fit the perception noise model to the rendered camera: errors, dropout, occlusion."""
    try:
        check_output_dir(out)
        from spibot.commands.calibrate_perception import run_calibrate_perception_command

        run_calibrate_perception_command(n, out, seed_base, config_path=config)
    except ConfigError as error:
        _fail(str(error))


@app.command()
def keygen(
    out: Annotated[Path, typer.Option(help="Key file to write (32 random bytes, mode 0600).")],
    force: Annotated[
        bool, typer.Option("--force", help="Replace an existing key file (cuts off its holders).")
    ] = False,
) -> None:
    """Make the MAVLink signing key the robot and the drone share; install it on both."""
    from spibot.link.keys import KeyFileError, generate_key

    try:
        check_output_file(out)
        path = generate_key(out, overwrite=force)
    except (ConfigError, KeyFileError) as error:
        _fail(str(error))
    typer.echo(
        f"wrote {path} (mode 0600). Install the same file on the robot and on the drone's "
        "companion computer over a wired connection (docs/link_security.md)."
    )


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
        float | None,
        _number(
            "--seconds",
            "Stop after this long (default: run until Ctrl-C).",
            0,
            ROBOT_MAX_S,
            lo_open=True,
        ),
    ] = None,
    link_key: Annotated[
        Path | None,
        typer.Option(
            "--link-key",
            help="The 32-byte MAVLink signing key shared with the drone (spibot keygen); its "
            ".state file beside it keeps the signing timestamps across boots. Required.",
        ),
    ] = None,
    clock: Annotated[
        str | None,
        typer.Option(
            "--clock",
            help="Time base: monotonic, or sitl:PATH (a SITL world's clock, docs/sitl.md). "
            "Default: the hardware config's `clock`, else monotonic.",
        ),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="YAML with the robot's behaviour sections of spibot mission --config: runtime "
            "(tick, link failsafe, behaviours, gait, estimator) and selection. Default: the "
            "defaults.",
        ),
    ] = None,
) -> None:
    """Run the onboard robot loop on the real SPIBOT (Jetson): hardware devices, SiK radio."""
    from spibot.link.keys import KeyFileError
    from spibot.robot.onboard import run_onboard_hardware

    _check_planner(planner)
    if link_key is None:
        _fail("--link-key FILE is required: the link is signed (make one with spibot keygen)")
    if clock is not None and not (clock == "monotonic" or clock.startswith("sitl:")):
        _fail(f"--clock must be monotonic or sitl:PATH, not {clock!r}")
    try:
        check_output_dir(log_dir, "--log-dir")
        stats = run_onboard_hardware(
            hardware_config,
            radio,
            planner,
            log_dir,
            seconds,
            key_path=link_key,
            clock_spec=clock,
            params_path=config,
        )
    except (ConfigError, KeyFileError) as error:
        _fail(str(error))
    except ModuleNotFoundError as error:  # a driver library: name the extra that brings it
        from spibot.commands.extras import install_hint

        _fail(install_hint(error, "robot"))
    except (OSError, ImportError) as error:
        _fail(f"cannot open the robot's devices: {error}")
    typer.echo(f"{stats.ticks} ticks, {stats.overruns} overruns, worst {stats.worst_tick_s:.4f} s")


@app.command()
def drone(
    config: Annotated[
        Path,
        typer.Option(
            "--config",
            help="The drone program's YAML (examples/drone.yaml lists every field): link_key, "
            "radio, camera (+ calibration_file), detector, autopilot, winch, mission, target.",
        ),
    ],
    check: Annotated[
        bool,
        typer.Option(
            "--check",
            help="Validate the YAML and load the key and camera calibration it names; open no "
            "device, fly nothing. Exit 0 if the config is good.",
        ),
    ] = False,
    log_dir: Annotated[
        Path | None,
        typer.Option(help="Directory for the MCAP log (default: the config's log_dir)."),
    ] = None,
    seconds: Annotated[
        float | None,
        _number(
            "--seconds",
            "Stop after this long, mission or not (bench tests; default: until the mission "
            "ends or Ctrl-C).",
            0,
            ROBOT_MAX_S,
            lo_open=True,
        ),
    ] = None,
) -> None:
    """Run the drone program on the companion computer: locate the case, fly the mission.

    Camera + AprilTag detector, the autopilot over MAVLink (ArduPilot GUIDED or PX4 OFFBOARD;
    never arms, takes off or changes mode unless the config allows), the MX-64AR winch and the
    signed SiK link to the robot. Ctrl-C or SIGTERM: the winch holds, the autopilot is left
    holding position, the log is closed. Exit 0 when the mission retrieved the case, 1 when it
    ended otherwise or a device could not be opened (the error names it), 2 on a bad config.
    docs/drone.md: hardware, wiring, calibration.
    """
    try:
        from spibot.commands.drone import check_drone_config, run_drone_command
    except ModuleNotFoundError as error:  # OpenCV, the detector: name the extra that brings them
        from spibot.commands.extras import install_hint

        _fail(install_hint(error, "drone"))
    try:
        program_config = check_drone_config(config)
        if log_dir is not None:
            check_output_dir(log_dir, "--log-dir")
    except ConfigError as error:
        _fail(str(error))
    if check:
        typer.echo(f"{config}: ok")
        return
    try:
        stats = run_drone_command(program_config, log_dir, seconds)
    except OSError as error:
        _fail(f"cannot open the drone's devices: {error}", code=1)
    except ModuleNotFoundError as error:  # the winch's dynamixel-sdk
        from spibot.commands.extras import install_hint

        _fail(install_hint(error, "drone"))
    typer.echo(
        f"ended by {stats.ended_by}: phase {stats.phase or '-'}, outcome {stats.outcome or '-'}; "
        f"{stats.ticks} ticks, {stats.overruns} overruns, worst {stats.worst_tick_s:.4f} s"
    )
    if stats.outcome != "success":
        raise typer.Exit(1)


@app.command()
def sitl(
    scenario: Annotated[str, typer.Option(help="Scenario name (pontoon, grass, ...).")] = "pontoon",
    seed: Annotated[int, _seed_option()] = 0,
    planner: Annotated[str, typer.Option(help="affordance | fsm | bt")] = "affordance",
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("runs/sitl"),
    speed: Annotated[
        float | None,
        _number(
            "--speed",
            "Run paced at this many simulated seconds per wall second (default: lock-step, "
            "the world waits for both programs every tick).",
            0,
            MAX_LIVE_SPEED,
            lo_open=True,
        ),
    ] = None,
    target: Annotated[
        str,
        typer.Option(
            help="How the drone program knows where the case is: fixed (the position "
            "spibot mission gives its drone) | camera (it locates the case itself)."
        ),
    ] = "fixed",
    config: ConfigOpt = None,
    kill: Annotated[
        str | None,
        typer.Option(
            "--kill", help="Fault injection: SIGKILL robot or drone at a sim time, e.g. robot@40."
        ),
    ] = None,
) -> None:
    """One mission in SITL: the world, `spibot robot` and `spibot drone` as three processes.

    The world serves every device over the protocol its real driver speaks (ptys, an I2C/GPIO
    sensor block, a UDP autopilot, a camera socket) and a simulated clock; report.json is
    spibot mission's plus `processes` and per-device counters. docs/sitl.md.
    """
    _check_planner(planner)
    from spibot.commands.sitl import run_sitl_command
    from spibot.sitl.orchestrator import SitlError

    try:
        check_output_dir(out)
        run_sitl_command(
            scenario=scenario,
            seed=seed,
            planner=planner,
            out=out,
            speed=speed,
            target=target,
            config_path=config,
            kill=kill,
            say=typer.echo,
        )
    except ConfigError as error:
        _fail(str(error))
    except SitlError as error:
        _fail(str(error), code=1)


# `spibot hw ...`: bring-up tools for the real robot (spibot/commands/hw.py, docs/hardware.md).
app.add_typer(hw_app, name="hw")


def main() -> None:
    """The `spibot` entry point: a command whose extra is not installed (`spibot mission` on
    a lean `spibot[robot]` install) ends with one line naming the pip command. `robot` and
    `drone` name their own extras; what reaches here is a simulation command's."""
    from spibot.commands.extras import missing_library

    try:
        app()
    except ModuleNotFoundError as error:
        message = missing_library(error, simulation=True)
        if message is None:
            raise
        typer.secho(f"error: {message}", err=True, fg=typer.colors.RED)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
