"""Campaigns: many randomized missions per planner, on a process pool or a Ray cluster.

Three parts, in this order:
- suites: YAML files of weighted conditions (scenario, sea state, overrides of the
  MissionConfig, of the scenario's parameters and of its perception model), shipped in
  spibot/experiments/suites/ or given by path; validated whole before any mission runs;
- running: mission i of every planner uses seed seed_base + i and entry `assignment(n)[i]`
  (a smooth weighted round-robin: a fixed sequence depending only on the weights), so planners
  meet identical worlds. Each job returns a compact row (no trajectory) computed in the worker,
  including the oracle bound. Jobs are made lazily and at most a few per worker are in flight
  (`in_flight_limit`), rows are handed to `on_result` as they finish, and a caller that writes
  them out (the CLI: `campaign_store`) need not keep them: memory stays flat in the number of
  missions. Rows are sorted by (planner, seed): the numbers do not depend on the worker count,
  the backend, or whether the campaign was resumed (finished jobs are skipped, never rerun);
- aggregation: per-planner success with Wilson CIs, ground-time quantiles, retries, action
  switching, failure reasons, oracle ratios, claimed-vs-true counts, per-entry breakdowns and
  paired planner comparisons on shared seeds. Wall/CPU time is kept apart under "timing".

The mission function is injectable (a "module:function" reference resolved in the worker, so
it pickles for spawn/forkserver and Ray alike): fn(scenario, seed, planner, config, spec) ->
report dict with the keys of spibot.experiments.mission's report.
"""

from __future__ import annotations

import dataclasses
import importlib
import itertools
import multiprocessing
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Collection, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, model_validator

from spibot.config import (
    ConfigError,
    FieldValueError,
    ParamsModel,
    error_items,
    format_validation_error,
    load_model,
)
from spibot.core.planners import PLANNER_NAMES
from spibot.experiments import stats
from spibot.experiments.mission import MissionConfig
from spibot.experiments.oracle import mission_oracle
from spibot.world.fault_catalog import FAULT_TYPES, PAPER_SITES, fault_type
from spibot.world.perception_model import PerceptionParams
from spibot.world.scenarios import EpisodeSpec, ScenarioParams, sample_episode, scenario_params

SUITES_DIR = Path(__file__).with_name("suites")
REAL_MISSION = "spibot.experiments.campaign:simulate_mission"
# Row fields that measure the machine, not the mission: excluded from every aggregate.
TIMING_FIELDS: tuple[str, ...] = ("wall_time_s", "cpu_time_s", "worker")
# Jobs in flight per worker (or per Ray CPU): enough to keep every worker busy while results
# travel back, few enough that 100k missions never sit in a queue (or Ray's object store).
IN_FLIGHT_PER_WORKER = 2
RAY_RESOURCES_REFRESH_S = 10.0  # how often an autoscaling cluster's CPU count is re-read
RAY_SYSTEM_RETRIES = 2  # reruns of a job whose Ray worker or node died (not mission errors)


class CampaignError(RuntimeError):
    """A campaign cannot run as asked (missing backend, bad arguments)."""


# --- suites -------------------------------------------------------------------------------


def deep_merge(base: dict, override: dict) -> dict:
    """A copy of `base` with `override` merged in, nested dicts merged key by key."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _inner_error(error: ValidationError, prefix: str) -> str:
    parts = []
    for loc, message in error_items(error):
        parts.append(f"{prefix}.{loc}: {message}" if loc else f"{prefix}: {message}")
    return "; ".join(parts)


class SuiteEntry(ParamsModel):
    """One condition of a suite."""

    scenario: str = Field(description="Scenario name (spibot.world.scenarios.SCENARIO_NAMES).")
    sea_state: Literal["SS2", "SS3", "SS4"] | None = Field(
        None, description="Sea state of ship_deck (WMO SS2-SS4)."
    )
    terrain_kind: Literal["grass", "coastal_mats"] | None = Field(
        None, description="Ground of uneven_landing."
    )
    label: str | None = Field(None, description="Name in tables; default scenario[/sea state].")
    weight: float = Field(1.0, gt=0, description="Relative share of the campaign's missions.")
    config: MissionConfig = Field(
        default_factory=MissionConfig,
        description="MissionConfig overrides (only the fields written are applied).",
    )
    scenario_overrides: dict[str, Any] = Field(
        default_factory=dict,
        description="ScenarioParams fields to change, e.g. wind_speed_mps, perception_preset.",
    )
    perception: PerceptionParams | None = Field(
        None, description="PerceptionParams fields to change on top of the scenario's preset."
    )
    fault_type: str | None = Field(
        None,
        description="Fault type of the faults campaign (rows and summary `faults.<type>`): a "
        "name of spibot.world.fault_catalog.FAULT_TYPES takes its plan when config.faults is "
        "not written; any other name labels the entry's own config.faults.",
    )

    @model_validator(mode="after")
    def _check(self) -> SuiteEntry:
        self.scenario_params()  # a bad name or override fails here, naming the field
        return self

    @property
    def name(self) -> str:
        if self.label:
            return self.label
        return f"{self.scenario}/{self.sea_state}" if self.sea_state else self.scenario

    def scenario_params(self) -> ScenarioParams:
        try:
            base = scenario_params(self.scenario, self.sea_state, self.terrain_kind)
        except ConfigError as error:
            raise FieldValueError("scenario", str(error)) from None
        if not self.scenario_overrides:
            return base
        if "name" in self.scenario_overrides:
            raise ValueError("scenario_overrides.name: the name is set by `scenario`")
        merged = deep_merge(base.model_dump(), self.scenario_overrides)
        try:
            return ScenarioParams.model_validate(merged)
        except ValidationError as error:
            raise ValueError(_inner_error(error, "scenario_overrides")) from None

    def perception_overrides(self) -> dict:
        return {} if self.perception is None else self.perception.model_dump(exclude_unset=True)


class FaultMatrix(ParamsModel):
    """The faults campaign: every fault type on every site (drone faults also on the deck)."""

    types: list[str] = Field(
        default_factory=lambda: list(FAULT_TYPES),
        min_length=1,
        description="Fault types (spibot.world.fault_catalog.FAULT_TYPES); default all.",
    )
    sites: list[str] = Field(
        default_factory=lambda: list(PAPER_SITES), min_length=1, description="Scenarios."
    )
    drone_sites: list[str] = Field(
        default_factory=lambda: ["ship_deck"],
        description="Extra scenarios of the drone-side fault types (ship deck: SS3 preset).",
    )

    @model_validator(mode="after")
    def _check(self) -> FaultMatrix:
        for i, name in enumerate(self.types):
            if name not in FAULT_TYPES:
                raise FieldValueError(
                    f"types.{i}", f"unknown fault type {name!r}; known: {', '.join(FAULT_TYPES)}"
                )
        return self

    def entries(self) -> list[SuiteEntry]:
        """One entry per (type, site); a type's sites share its weight equally."""
        out = []
        for name in self.types:
            kind = FAULT_TYPES[name]
            sites = self.sites + (self.drone_sites if kind.drone_fault else [])
            for site in sites:
                out.append(
                    SuiteEntry(
                        scenario=site,
                        label=f"{name}/{site}",
                        weight=12.0 / len(sites),  # integers for 1-4 sites: exact shares
                        config=MissionConfig(faults=list(kind.events)),
                        fault_type=name,
                    )
                )
        return out


class Suite(ParamsModel):
    """A named list of weighted conditions."""

    name: str = Field(description="Suite name (tables, summary.json).")
    description: str = Field("", description="What the suite is for.")
    default_n: int = Field(
        10, ge=1, le=100_000, description="Missions per planner when --n is not given."
    )
    config: MissionConfig = Field(
        default_factory=MissionConfig,
        description="MissionConfig overrides for every entry (entries override these).",
    )
    entries: list[SuiteEntry] = Field(default_factory=list, description="The conditions.")
    fault_matrix: FaultMatrix | None = Field(
        None,
        description="Faults campaign: adds an entry per (fault type, site); --n then counts "
        "missions per fault type (docs/faults.md).",
    )

    @model_validator(mode="after")
    def _expand(self) -> Suite:
        if self.fault_matrix is not None:
            self.entries = [*self.entries, *self.fault_matrix.entries()]
            self.fault_matrix = None  # expanded once (a re-validated copy must not add more)
        if not self.entries:
            raise FieldValueError("entries", "a suite needs entries or a fault_matrix")
        return self

    def missions(self, n: int) -> int:
        """Missions per planner for --n: n, or n per fault type when entries have types."""
        return n * max(1, len({e.fault_type for e in self.entries if e.fault_type}))

    def assignment(self, n: int) -> list[int]:
        """Entry index of missions 0..n-1 (a prefix of one fixed sequence). With fault types:
        type after type in turn, each type's sites in turn (equal missions per type)."""
        groups: dict[str, list[int]] = {}
        for i, entry in enumerate(self.entries):
            if entry.fault_type:
                groups.setdefault(entry.fault_type, []).append(i)
        if not groups:
            return entry_sequence([e.weight for e in self.entries], n)
        order = list(groups.values())
        return [
            order[i % len(order)][(i // len(order)) % len(order[i % len(order)])] for i in range(n)
        ]

    def mission_config(self, entry: int, base: MissionConfig | None = None) -> MissionConfig:
        """base (the user's --config) < the suite's config < the entry's config."""
        data = (base or MissionConfig()).model_dump()
        data = deep_merge(data, self.config.model_dump(exclude_unset=True))
        data = deep_merge(data, self.entries[entry].config.model_dump(exclude_unset=True))
        try:
            return MissionConfig.model_validate(data)
        except ValidationError as error:
            raise ConfigError(
                format_validation_error(error, f"suite {self.name} entries.{entry}.config")
            ) from None


def entry_sequence(weights: list[float], n: int) -> list[int]:
    """Smooth weighted round-robin: every prefix is within one mission of the exact shares.

    Exact rational arithmetic, ties to the lowest index: the same weights give the same
    sequence on every machine.
    """
    w = [Fraction(x) for x in weights]
    total = sum(w)
    current = [Fraction(0)] * len(w)
    out: list[int] = []
    for _ in range(n):
        current = [c + wi for c, wi in zip(current, w, strict=True)]
        pick = max(range(len(w)), key=lambda j: (current[j], -j))
        current[pick] -= total
        out.append(pick)
    return out


def episode_for(entry: SuiteEntry, seed: int) -> EpisodeSpec:
    """The episode of `seed` under this entry's scenario and perception overrides."""
    spec = sample_episode(entry.scenario_params(), seed)
    overrides = entry.perception_overrides()
    if overrides:
        perception = PerceptionParams.model_validate(spec.perception.model_dump() | overrides)
        spec = dataclasses.replace(spec, perception=perception)
    return spec


def builtin_suites() -> list[str]:
    """Names of the suites shipped with the package."""
    return sorted(p.stem for p in SUITES_DIR.glob("*.yaml"))


def load_suite(name_or_path: str | Path) -> Suite:
    """A shipped suite by name (smoke, paper, hard) or a suite YAML file by path."""
    text = str(name_or_path)
    path = Path(text)
    if not (text.endswith((".yaml", ".yml")) or path.exists()):
        path = SUITES_DIR / f"{text}.yaml"
        if not path.exists():
            raise ConfigError(
                f"unknown suite {text!r}: not a file, and not one of {', '.join(builtin_suites())}"
            )
    return load_model(Suite, path)


# --- jobs ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class MissionJob:
    """One mission of a campaign: everything a worker needs, picklable."""

    planner: str
    seed: int
    index: int
    entry_index: int
    entry: SuiteEntry
    config: MissionConfig
    mission_fn: str = REAL_MISSION


def simulate_mission(
    scenario: str, seed: int, planner: str, config: MissionConfig, spec: EpisodeSpec
) -> dict:
    """The real thing: one full MuJoCo mission (spibot.experiments.mission.run_mission)."""
    from spibot.experiments.mission import run_mission

    return run_mission(scenario, seed, planner, config, spec=spec).report


def resolve(ref: str) -> Callable[..., dict]:
    """'package.module:function' -> the function."""
    module, _, name = ref.partition(":")
    if not name:
        raise CampaignError(f"mission function reference must be 'module:function', not {ref!r}")
    return getattr(importlib.import_module(module), name)


def _round(x: Any, nd: int = 4) -> Any:
    return None if x is None else round(float(x), nd)


def mission_row(report: dict, job: MissionJob) -> dict:
    """The compact per-mission row of a report (what missions.jsonl holds)."""
    oracle = mission_oracle(report, job.config.runtime.behaviours)
    ground = report.get("ground_time_s")
    success = bool(report.get("success"))
    ratio = None
    if success and ground is not None and oracle is not None and oracle.total_s > 0:
        ratio = ground / oracle.total_s
    return {
        "planner": job.planner,
        "seed": job.seed,
        "index": job.index,
        "entry": job.entry_index,
        "entry_label": job.entry.name,
        "scenario": report.get("scenario", job.entry.scenario),
        "sea_state": (report.get("episode") or {}).get("sea_state", job.entry.sea_state),
        "success": success,
        "claimed_success": bool(report.get("claimed_success")),
        "attempts": int(report.get("attempts") or 0),
        "retries": int(report.get("retries") or 0),
        "ground_time_s": _round(ground) if success else None,
        "mission_time_s": _round(report.get("mission_time_s")),
        "failure_reason": None if success else (report.get("failure_reason") or "unknown"),
        "retry_reasons": list((report.get("drone") or {}).get("retry_reasons") or []),
        "action_switches": int(report.get("action_switches") or 0),
        "action_switches_per_s": _round(report.get("action_switches_per_s")),
        "ground_phase_s": _round(report.get("ground_phase_s")),
        "sim_time_s": _round(report.get("sim_time_s")),
        "oracle": None if oracle is None else oracle.to_dict(),
        "oracle_ratio": _round(ratio),
        "error": None,
    } | fault_fields(report, job.entry.fault_type)


def _detect_devices(fault_name: str | None, injected: list[dict]) -> set[str]:
    if fault_name in FAULT_TYPES:
        return set(fault_type(fault_name).detect_devices)
    return {str(f["device"]) for f in injected}


def fault_fields(report: dict, fault_name: str | None) -> dict:
    """The row's fault columns: type, ground-truth safety, whether and how fast it was seen."""
    safety = report.get("safety") or {}
    injected = report.get("faults_injected") or []
    success = bool(report.get("success"))
    unsafe = bool(safety.get("unsafe"))
    onsets = [f["t_on"] for f in injected if f.get("t_on") is not None]
    devices = _detect_devices(fault_name, injected)
    onset = min(onsets) if onsets else None
    seen = [
        d["t"]
        for d in report.get("faults_detected") or []
        if str(d["device"]).split(":")[0] in devices and (onset is None or d["t"] >= onset - 0.05)
    ]
    latency = None if onset is None or not seen else round(min(seen) - onset, 3)
    return {
        "fault_type": fault_name,
        "fault_armed": bool(onsets),
        "unsafe": unsafe,
        "unsafe_reasons": list(safety.get("reasons") or []),
        "safe_abort": not success and not unsafe,
        "fault_detected": bool(seen),
        "detection_latency_s": latency,
    }


def error_row(job: MissionJob, message: str) -> dict:
    """The failed row of a job that raised (or whose worker died) instead of reporting."""
    return {
        "planner": job.planner,
        "seed": job.seed,
        "index": job.index,
        "entry": job.entry_index,
        "entry_label": job.entry.name,
        "scenario": job.entry.scenario,
        "sea_state": job.entry.sea_state,
        "success": False,
        "claimed_success": False,
        "attempts": 0,
        "retries": 0,
        "ground_time_s": None,
        "mission_time_s": None,
        "failure_reason": "error",
        "retry_reasons": [],
        "action_switches": 0,
        "action_switches_per_s": None,
        "ground_phase_s": None,
        "sim_time_s": None,
        "oracle": None,
        "oracle_ratio": None,
        "error": message[:500],
    } | {
        "fault_type": job.entry.fault_type,
        "fault_armed": False,
        "unsafe": False,
        "unsafe_reasons": [],
        "safe_abort": False,
        "fault_detected": False,
        "detection_latency_s": None,
    }


def run_job(job: MissionJob) -> dict:
    """Run one job where this is called (a worker); a crashing mission becomes a failed row."""
    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        spec = episode_for(job.entry, job.seed)
        report = resolve(job.mission_fn)(spec.scenario, job.seed, job.planner, job.config, spec)
        row = mission_row(report, job)
    except Exception as error:  # noqa: BLE001 - one broken mission must not sink a campaign
        row = error_row(job, f"{type(error).__name__}: {error}")
    row["wall_time_s"] = round(time.perf_counter() - wall0, 3)
    row["cpu_time_s"] = round(time.process_time() - cpu0, 3)
    row["worker"] = os.getpid()
    return row


def iter_jobs(
    suite: Suite,
    planners: Iterable[str],
    n: int,
    seed_base: int = 0,
    base_config: MissionConfig | None = None,
    mission_fn: str = REAL_MISSION,
    skip: Collection[tuple[str, int]] = (),
) -> Iterator[MissionJob]:
    """The jobs of a campaign, made one at a time (planner by planner, seed by seed): mission
    i of every planner uses seed seed_base + i. Jobs whose (planner, seed) is in `skip` (a
    resumed campaign's finished ones) are left out. Arguments are checked at once."""
    if n < 1:
        raise CampaignError(f"--n must be >= 1, not {n}")
    if seed_base < 0:
        raise CampaignError(f"--seed-base must be >= 0, not {seed_base}")
    planners = list(planners)
    for name in planners:
        if name not in PLANNER_NAMES:
            raise CampaignError(f"unknown planner {name!r}; valid: {', '.join(PLANNER_NAMES)}, all")
    configs = {j: suite.mission_config(j, base_config) for j in range(len(suite.entries))}
    assignment = suite.assignment(suite.missions(n))
    return (
        MissionJob(p, seed_base + i, i, e, suite.entries[e], configs[e], mission_fn)
        for p in planners
        for i, e in enumerate(assignment)
        if (p, seed_base + i) not in skip
    )


def make_jobs(
    suite: Suite,
    planners: Iterable[str],
    n: int,
    seed_base: int = 0,
    base_config: MissionConfig | None = None,
    mission_fn: str = REAL_MISSION,
) -> list[MissionJob]:
    """The jobs of a campaign as a list (see iter_jobs)."""
    return list(iter_jobs(suite, planners, n, seed_base, base_config, mission_fn))


def planners_for(name: str) -> list[str]:
    """`all` -> the three planners; a single name -> [name]."""
    if name == "all":
        return list(PLANNER_NAMES)
    if name not in PLANNER_NAMES:
        raise CampaignError(f"unknown planner {name!r}; valid: {', '.join(PLANNER_NAMES)}, all")
    return [name]


# --- backends -----------------------------------------------------------------------------


def _warm_worker() -> None:
    # Import the stack once per worker process so the first job does not pay for it.
    importlib.import_module("spibot.experiments.mission")


def _mp_context() -> multiprocessing.context.BaseContext:
    # Never plain fork: the parent may hold MuJoCo/OpenGL state and threads (rich, Ray).
    # forkserver forks workers from a clean server that has imported the stack once.
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["spibot.experiments.mission"])
        return ctx
    return multiprocessing.get_context("spawn")


def in_flight_limit(slots: int) -> int:
    """Jobs submitted ahead of the results: IN_FLIGHT_PER_WORKER per worker, at least 2."""
    return max(2, IN_FLIGHT_PER_WORKER * slots)


def _stream(
    jobs: Iterable[MissionJob],
    limit: Callable[[], int],
    submit: Callable[[MissionJob], Any],
    wait_some: Callable[[list], tuple[list, list]],
    result: Callable[[Any], dict],
) -> Iterator[dict]:
    """Rows as they finish, with at most limit() jobs submitted and not yet collected."""
    pending: list = []
    for job in jobs:
        pending.append(submit(job))
        while len(pending) >= limit():
            done, pending = wait_some(pending)
            yield from (result(handle) for handle in done)
    while pending:
        done, pending = wait_some(pending)
        yield from (result(handle) for handle in done)


def _pool_wait(pending: list) -> tuple[list, list]:
    done, rest = wait(pending, return_when=FIRST_COMPLETED)
    return list(done), list(rest)


def _stream_local(jobs: Iterable[MissionJob], workers: int) -> Iterator[dict]:
    if workers == 1:
        yield from (run_job(job) for job in jobs)
        return
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=_mp_context(), initializer=_warm_worker
    )
    try:
        limit = in_flight_limit(workers)
        yield from _stream(
            jobs,
            lambda: limit,
            lambda job: pool.submit(run_job, job),
            _pool_wait,
            lambda fut: fut.result(),
        )
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)  # Ctrl-C: do not wait for the queue
        raise
    pool.shutdown(wait=True)


def _import_ray():
    try:
        import ray
    except ImportError:
        raise CampaignError(
            "--backend ray needs Ray: pip install 'spibot[ray]' (or pip install ray)"
        ) from None
    return ray


def _driver_paths() -> list[str]:
    """The driver's own import directories (a checkout, a tests folder), not the interpreter's.

    Ray workers of a separately started cluster import spibot from their own installation;
    these let a mission function defined beside the driver resolve on the same machine too.
    Paths that do not exist on a worker are ignored there.
    """
    roots = {os.path.realpath(p) for p in (sys.prefix, sys.base_prefix, sys.exec_prefix)}
    out = []
    for entry in sys.path:
        real = os.path.realpath(entry or ".")
        inside = any(real == r or real.startswith(r + os.sep) for r in roots)
        if not inside and "site-packages" not in real and os.path.isdir(real):
            out.append(real)
    return list(dict.fromkeys(out))


def _ray_init(ray: Any, workers: int, address: str | None) -> None:
    paths = _driver_paths()
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
    if paths:
        kwargs["runtime_env"] = {"env_vars": {"PYTHONPATH": os.pathsep.join(paths)}}
    if address is None:
        ray.init(address=None, num_cpus=workers, **kwargs)  # a local instance of this size
    else:
        ray.init(address=address, **kwargs)  # a running cluster: "auto" or host:port


class _RayLimit:
    """In flight on Ray: IN_FLIGHT_PER_WORKER per cluster CPU (re-read as an autoscaler adds
    nodes; queued tasks are what makes it add them), at least that per --workers."""

    def __init__(self, ray: Any, workers: int) -> None:
        self.ray, self.workers = ray, workers
        self.checked = -float("inf")
        self.value = in_flight_limit(workers)

    def __call__(self) -> int:
        now = time.monotonic()
        if now - self.checked >= RAY_RESOURCES_REFRESH_S:
            self.checked = now
            cpus = int(self.ray.cluster_resources().get("CPU", 0))
            self.value = in_flight_limit(max(cpus, self.workers))
        return self.value


def _stream_ray(jobs: Iterable[MissionJob], workers: int, address: str | None) -> Iterator[dict]:
    ray = _import_ray()
    started = False
    if not ray.is_initialized():
        _ray_init(ray, workers, address)
        started = True
    try:
        # Retried only on system failures (a node lost to spot preemption, a worker killed):
        # a job gives the same row wherever it runs. run_job turns mission errors into rows.
        remote = ray.remote(num_cpus=1, max_retries=RAY_SYSTEM_RETRIES)(run_job)
        jobs_of: dict = {}

        def submit(job: MissionJob) -> Any:
            ref = remote.remote(job)
            jobs_of[ref] = job
            return ref

        def wait_some(pending: list) -> tuple[list, list]:
            return ray.wait(pending, num_returns=1)

        def result(ref: Any) -> dict:
            job = jobs_of.pop(ref)
            try:
                return ray.get(ref)
            except ray.exceptions.RayError as error:  # its worker died RAY_SYSTEM_RETRIES + 1 x
                row = error_row(job, f"{type(error).__name__}: {error}")
                return row | {"wall_time_s": 0.0, "cpu_time_s": 0.0, "worker": -1}

        yield from _stream(jobs, _RayLimit(ray, workers), submit, wait_some, result)
    finally:
        if started:
            ray.shutdown()


def run_jobs(
    jobs: Iterable[MissionJob],
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    on_result: Callable[[dict], None] | None = None,
    keep_rows: bool = True,
) -> list[dict]:
    """Run jobs on a backend, each row to on_result as it finishes; the rows sorted by
    (planner, seed), or [] with keep_rows=False (the caller keeps what it needs)."""
    if workers < 1:
        raise CampaignError(f"--workers must be >= 1, not {workers}")
    if backend == "local":
        if address is not None:
            raise CampaignError("--address applies to --backend ray only")
        stream = _stream_local(jobs, workers)
    elif backend == "ray":
        stream = _stream_ray(jobs, workers, address)
    else:
        raise CampaignError(f"--backend must be local or ray, not {backend!r}")
    rows: list[dict] = []
    for row in stream:
        if on_result is not None:
            on_result(row)
        if keep_rows:
            rows.append(row)
    return sorted(rows, key=lambda r: (r["planner"], r["seed"]))


# --- aggregation --------------------------------------------------------------------------


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None


def _group_stats(rows: list[dict]) -> dict:
    n = len(rows)
    k = sum(r["success"] for r in rows)
    lo, hi = stats.wilson_ci(k, n)
    ground = [r["ground_time_s"] for r in rows if r["success"] and r["ground_time_s"] is not None]
    g = stats.describe(ground)
    switches = [r["action_switches_per_s"] for r in rows if r["action_switches_per_s"] is not None]
    return {
        "n": n,
        "successes": k,
        "success_rate": k / n if n else None,
        "success_ci95": [lo, hi],
        "ground_time_s": {"median": g.median, "p90": g.p90, "mean": g.mean, "n": g.n},
    } | {"_switches": switches}


def _planner_stats(rows: list[dict]) -> dict:
    out = _group_stats(rows)
    switches = out.pop("_switches")
    ratios = [r["oracle_ratio"] for r in rows if r["oracle_ratio"] is not None]
    oracle_s = [r["oracle"]["oracle_s"] for r in rows if r["oracle"] is not None]
    confusion = {
        "claimed_and_true": sum(r["claimed_success"] and r["success"] for r in rows),
        "claimed_but_false": sum(r["claimed_success"] and not r["success"] for r in rows),
        "true_but_unclaimed": sum(r["success"] and not r["claimed_success"] for r in rows),
        "neither": sum(not r["claimed_success"] and not r["success"] for r in rows),
    }
    failures = Counter(r["failure_reason"] for r in rows if not r["success"])
    # Why landings were abandoned, over all attempts (what the failures hide: a success after
    # two retries counts here too). The detail after a second ':' (a load value) is dropped.
    retry_reasons = Counter(
        ":".join(reason.split(":")[:2])
        if reason.startswith("retry_request")
        else reason.split(":")[0]
        for r in rows
        for reason in r.get("retry_reasons", [])
    )
    return out | {
        "retry_reasons": dict(sorted(retry_reasons.items())),
        "retries_per_mission": _mean([r["retries"] for r in rows]),
        "action_switches_per_s": _mean(switches),
        "action_switches_per_s_p90": stats.quantile(switches, 0.9),
        "failures": dict(sorted(failures.items())),
        "errors": sum(r["error"] is not None for r in rows),
        "oracle": {
            "median_ratio": stats.quantile(ratios, 0.5),
            "p90_ratio": stats.quantile(ratios, 0.9),
            "median_oracle_s": stats.quantile(oracle_s, 0.5),
            "n": len(ratios),
        },
        "claimed_vs_true": confusion,
    }


def paired_rows(rows_a: list[dict], rows_b: list[dict]) -> dict:
    """Two campaigns' rows paired by seed: success (McNemar) and ground time (sign test)."""
    by_seed_b = {r["seed"]: r for r in rows_b}
    pairs = [(a, by_seed_b[a["seed"]]) for a in rows_a if a["seed"] in by_seed_b]
    success = stats.paired_success(
        [a["success"] for a, _ in pairs], [b["success"] for _, b in pairs]
    )
    both = [(a, b) for a, b in pairs if a["success"] and b["success"]]
    ground = stats.paired_difference(
        [a["ground_time_s"] for a, _ in both], [b["ground_time_s"] for _, b in both]
    )
    return {"success": success.to_dict(), "ground_time_diff_s": ground.to_dict()}


def aggregate(rows: list[dict]) -> dict:
    """The deterministic part of summary.json from mission rows (any order)."""
    rows = sorted(rows, key=lambda r: (r["planner"], r["seed"]))
    planners = sorted({r["planner"] for r in rows}, key=lambda p: (PLANNER_NAMES + (p,)).index(p))
    per = {p: [r for r in rows if r["planner"] == p] for p in planners}
    by_entry: dict[str, dict] = {}
    for p in planners:
        labels = sorted({r["entry_label"] for r in per[p]})
        by_entry[p] = {}
        for label in labels:
            group = _group_stats([r for r in per[p] if r["entry_label"] == label])
            group.pop("_switches")
            by_entry[p][label] = group
    paired = {
        f"{a} vs {b}": paired_rows(per[a], per[b]) for a, b in itertools.combinations(planners, 2)
    }
    out = {
        "planners": {p: _planner_stats(per[p]) for p in planners},
        "by_scenario": by_entry,
        "paired": paired,
    }
    faults = fault_stats(rows)
    if faults:
        out["faults"] = faults
    return out


def fault_stats(rows: list[dict]) -> dict:
    """summary.json `faults.<type>` (all planners together): the faults campaign's table.

    success / safe abort / unsafe are ground truth (a row is exactly one of them);
    detected_rate counts the missions whose fault was armed and reported by either program.
    """
    out: dict[str, dict] = {}
    for name in sorted({r["fault_type"] for r in rows if r.get("fault_type")}):
        group = [r for r in rows if r.get("fault_type") == name]
        n = len(group)
        armed = [r for r in group if r.get("fault_armed")]
        latencies = [
            r["detection_latency_s"] for r in armed if r["detection_latency_s"] is not None
        ]
        reasons = Counter(reason for r in group for reason in r.get("unsafe_reasons") or ())
        kind = FAULT_TYPES.get(name)
        out[name] = {
            "n": n,
            "success_rate": sum(r["success"] for r in group) / n,
            "safe_abort_rate": sum(bool(r.get("safe_abort")) for r in group) / n,
            "unsafe": sum(bool(r.get("unsafe")) for r in group),
            "detected_rate": sum(bool(r["fault_detected"]) for r in armed) / len(armed)
            if armed
            else None,
            "armed": len(armed),
            "detection_latency_s_median": stats.quantile(latencies, 0.5),
            "detection_latency_s_max": max(latencies) if latencies else None,
            "unsafe_reasons": dict(sorted(reasons.items())),
            "failures": dict(
                sorted(Counter(r["failure_reason"] for r in group if not r["success"]).items())
            ),
            "tolerated": None if kind is None else kind.tolerated,
            "errors": sum(r["error"] is not None for r in group),
        }
    return out


# What aggregate(), timing() and the plots read from a row (summary_row keeps only these).
SUMMARY_FIELDS: tuple[str, ...] = (
    "planner",
    "seed",
    "entry_label",
    "success",
    "claimed_success",
    "retries",
    "ground_time_s",
    "failure_reason",
    "retry_reasons",
    "action_switches_per_s",
    "oracle_ratio",
    "oracle",
    "error",
    "sim_time_s",
    "fault_type",
    "fault_armed",
    "unsafe",
    "unsafe_reasons",
    "safe_abort",
    "fault_detected",
    "detection_latency_s",
    *TIMING_FIELDS,
)


def summary_row(row: dict) -> dict:
    """The part of a row the summary needs (~1/3 of its memory): a campaign writes its full
    rows out and keeps these. aggregate() and timing() give the same numbers from either."""
    slim = {k: row.get(k) for k in SUMMARY_FIELDS}
    for key in ("planner", "entry_label", "failure_reason"):
        if isinstance(slim[key], str):
            slim[key] = sys.intern(slim[key])  # a handful of values over 100k rows
    slim["retry_reasons"] = tuple(row.get("retry_reasons") or ())
    slim["unsafe_reasons"] = tuple(row.get("unsafe_reasons") or ())
    oracle = row.get("oracle")
    slim["oracle"] = None if oracle is None else {"oracle_s": oracle["oracle_s"]}
    return slim


def timing(rows: list[dict], wall_s: float, backend: str, workers: int, resumed: int = 0) -> dict:
    """Machine-dependent figures, kept apart from the results. `resumed`: rows of an earlier
    run of a resumed campaign (in the sums, not in this run's missions per minute)."""
    per: dict[str, dict] = {}
    for p in sorted({r["planner"] for r in rows}):
        group = [r for r in rows if r["planner"] == p]
        per[p] = {
            "wall_time_s_sum": round(sum(r["wall_time_s"] for r in group), 3),
            "cpu_time_s_sum": round(sum(r["cpu_time_s"] for r in group), 3),
        }
    sim = sum(r["sim_time_s"] or 0.0 for r in rows)
    cpu = sum(r["cpu_time_s"] for r in rows)
    ran = len(rows) - resumed
    return {
        "backend": backend,
        "workers": workers,
        "campaign_wall_s": round(wall_s, 3),
        "missions_run": ran,
        "missions_resumed": resumed,
        "missions_per_minute": round(60.0 * ran / wall_s, 3) if wall_s > 0 and ran else None,
        "sim_rtf_per_core": round(sim / cpu, 3) if cpu > 0 else None,
        "worker_processes": len({r["worker"] for r in rows}),
        "per_planner": per,
    }


@dataclass
class CampaignResult:
    summary: dict
    rows: list[dict]


def campaign_summary(
    suite: Suite, n: int, seed_base: int, mission_fn: str, rows: list[dict]
) -> dict:
    """summary.json without its "timing": the campaign's identity and aggregate(rows)."""
    return {
        "suite": suite.name,
        "suite_description": suite.description,
        "entries": [e.name for e in suite.entries],
        "n": n,
        "seed_base": seed_base,
        "seeds": [seed_base, seed_base + suite.missions(n) - 1],
        "mission_fn": mission_fn,
    } | aggregate(rows)


def run_campaign(
    suite: Suite,
    planners: Iterable[str],
    n: int | None = None,
    seed_base: int = 0,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    base_config: MissionConfig | None = None,
    mission_fn: str = REAL_MISSION,
    on_result: Callable[[dict], None] | None = None,
    done_rows: Iterable[dict] = (),
) -> CampaignResult:
    """Run a campaign and aggregate it (no files written: see spibot.commands.campaign).

    `done_rows`: rows an interrupted run of the same campaign finished; their jobs are not
    run again, and the result equals an uninterrupted run's.
    """
    n = suite.default_n if n is None else n
    done = list(done_rows)
    skip = {(r["planner"], r["seed"]) for r in done}
    jobs = iter_jobs(suite, planners, n, seed_base, base_config, mission_fn, skip)
    wall0 = time.perf_counter()
    new = run_jobs(jobs, backend, workers, address, on_result)
    wall = time.perf_counter() - wall0
    rows = sorted(done + new, key=lambda r: (r["planner"], r["seed"]))
    summary = campaign_summary(suite, n, seed_base, mission_fn, rows)
    summary["timing"] = timing(rows, wall, backend, workers, resumed=len(done))
    return CampaignResult(summary, rows)
