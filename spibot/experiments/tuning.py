"""`spibot tune`: CMA-ES over the selection parameters, judged by campaigns, checked on held-out seeds.

The search space (`SEARCH_SPACE`) is the rule's shape: C_a (with D fixed: only C_a / D enters
the rule), C_d and the hysteresis (T_d: see the bounds); CMA-ES (the `cmaes` package) searches the unit cube
they are mapped to. The weights g of each candidate come from the precedence LP for its shape
(`solve_max_margin`, the way the defaults were derived): the specification's feasible set of g
is a sliver (LP margin 0.026), and free g perturbed by even 2 % of their range broke it in 20
of 20 draws, so a search over free g would spend its budget on rejects. Every candidate is
then checked on the dense grid (`check_precedence`, as `spibot check-weights`): one that
violates it costs no mission and scores `INFEASIBLE`. A feasible one runs a campaign of `n`
seeded missions on the training seeds; its score puts success first and the median ground
time second (lower is better):

    score = -SUCCESS_WEIGHT * success_rate + median_ground_time_s

The best candidate and the defaults then run on held-out seeds (never seen by the search),
paired by seed: McNemar's exact p for success, the sign test for ground time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from statistics import median
from typing import Any

import numpy as np

from spibot.core.precedence import Shape, check_precedence, solve_max_margin
from spibot.core.selection import SelectionParams
from spibot.experiments.campaign import REAL_MISSION, Suite, paired_rows, run_campaign
from spibot.experiments.mission.config import MissionConfig

SUCCESS_WEIGHT = 1e4  # one mission's success (>= 1/200) outweighs any ground-time difference
INFEASIBLE = 1e6  # a candidate that breaks the precedence specification


@dataclass(frozen=True)
class Dimension:
    """One tuned parameter: its name in SelectionParams (g.<action> for a weight) and bounds."""

    name: str
    low: float
    high: float

    def value(self, unit: float) -> float:
        return self.low + float(np.clip(unit, 0.0, 1.0)) * (self.high - self.low)

    def unit(self, value: float) -> float:
        return float(np.clip((value - self.low) / (self.high - self.low), 0.0, 1.0))


# Bounds: C_a over a 0.04-0.8 m "badly aligned" miss at D = 2 m; C_d over a 0.2-5 m distance
# band; a hysteresis up to ~3/4 of the defaults' LP margin (0.0265; the check rejects one at or
# above the candidate's own margin). T_d stays at its default: the precedence scan found only
# T_d = 0.25 m feasible in the brief's 0.25-0.5 m (docs/selection.md).
SEARCH_SPACE: tuple[Dimension, ...] = (
    Dimension("C_a", 1.0, 25.0),
    Dimension("C_d", 0.2, 5.0),
    Dimension("hysteresis", 0.0, 0.02),
)


def params_from_unit(x: np.ndarray, base: SelectionParams) -> SelectionParams:
    """The SelectionParams of a point of the unit cube: its shape, g from the LP for it."""
    data = base.model_dump()
    for dim, unit in zip(SEARCH_SPACE, x, strict=True):
        data[dim.name] = dim.value(unit)
    lp = solve_max_margin(Shape(data["C_a"], data["C_d"], data["T_d_m"], data["D_m"]))
    if lp.success and lp.margin > 0.0:
        data["g"] = {name: max(value, 1e-6) for name, value in lp.g.items()}
    return SelectionParams.model_validate(data)


def unit_from_params(params: SelectionParams) -> np.ndarray:
    return np.array([dim.unit(getattr(params, dim.name)) for dim in SEARCH_SPACE])


def campaign_score(rows: list[dict]) -> tuple[float, float, float | None]:
    """(score, success rate, median ground time of the successes) of a campaign's rows."""
    success_rate = sum(bool(r["success"]) for r in rows) / len(rows)
    grounds = [r["ground_time_s"] for r in rows if r["success"] and r["ground_time_s"]]
    ground = median(grounds) if grounds else None
    score = -SUCCESS_WEIGHT * success_rate + (ground if ground is not None else 60.0)
    return score, success_rate, ground


@dataclass
class Candidate:
    """One evaluated parameter set (index -1: the defaults) and how it scored."""

    index: int
    params: dict
    feasible: bool
    violations: int
    score: float
    success_rate: float | None = None
    median_ground_s: float | None = None

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class TuningResult:
    """Every candidate, the best, the defaults on the training seeds, the held-out comparison."""

    candidates: list[Candidate]
    best: Candidate
    defaults_train: Candidate
    holdout: dict
    settings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "settings": self.settings,
            "best": self.best.to_dict(),
            "defaults_on_training_seeds": self.defaults_train.to_dict(),
            "holdout": self.holdout,
            "candidates": [c.to_dict() for c in self.candidates],
        }


def _evaluate(
    index: int,
    params: SelectionParams,
    run: Callable[[SelectionParams, int], list[dict]],
    train_base: int,
) -> Candidate:
    check = check_precedence(params)
    dumped = params.model_dump()
    if not check.ok:
        n_bad = check.n_violations or len(check.violations)
        return Candidate(index, dumped, False, n_bad, INFEASIBLE + n_bad)
    rows = run(params, train_base)
    score, rate, ground = campaign_score(rows)
    return Candidate(index, dumped, True, 0, score, rate, ground)


def _holdout(
    best: SelectionParams,
    defaults: SelectionParams,
    run: Callable[[SelectionParams, int], list[dict]],
    holdout_base: int,
) -> dict:
    tuned_rows = run(best, holdout_base)
    default_rows = run(defaults, holdout_base)
    paired = paired_rows(tuned_rows, default_rows)
    tuned_score, tuned_rate, tuned_ground = campaign_score(tuned_rows)
    default_score, default_rate, default_ground = campaign_score(default_rows)
    return {
        "seeds": [holdout_base, holdout_base + len(tuned_rows) - 1],
        "tuned": {"success_rate": tuned_rate, "median_ground_s": tuned_ground},
        "defaults": {"success_rate": default_rate, "median_ground_s": default_ground},
        "paired_success": paired["success"],
        "paired_ground_time_diff_s": paired["ground_time_diff_s"],
        "tuned_beats_defaults": tuned_score < default_score,
    }


def tune(
    suite: Suite,
    n: int,
    budget: int,
    planner: str = "affordance",
    seed: int = 0,
    train_base: int = 500_000,
    holdout_base: int = 600_000,
    holdout_n: int | None = None,
    workers: int = 1,
    base_config: MissionConfig | None = None,
    mission_fn: str = REAL_MISSION,
    backend: str = "local",
    address: str | None = None,
    on_candidate: Callable[[Candidate], None] | None = None,
) -> TuningResult:
    """Search `budget` candidates with CMA-ES; the best against the defaults on held-out seeds.

    Training missions use seeds train_base..train_base+n-1 (the same for every candidate:
    paired), held-out ones holdout_base..+holdout_n-1 (default n).
    """
    from cmaes import CMA

    if n < 1 or budget < 1:
        raise ValueError(f"--n and --budget must be >= 1 (got n = {n}, budget = {budget})")
    base = base_config or MissionConfig()
    defaults = base.selection

    def run(params: SelectionParams, seed_base: int, count: int = n) -> list[dict]:
        config = base.model_copy(update={"selection": params})
        result = run_campaign(
            suite,
            [planner],
            count,
            seed_base,
            backend=backend,
            workers=workers,
            address=address,
            base_config=config,
            mission_fn=mission_fn,
        )
        return result.rows

    defaults_train = _evaluate(-1, defaults, run, train_base)
    candidates: list[Candidate] = []
    dims = len(SEARCH_SPACE)
    popsize = max(4, min(4 + int(3 * math.log(dims)), budget))  # < 4: no recombination
    optimizer = CMA(
        mean=unit_from_params(defaults),
        sigma=0.1,  # most of the cube breaks the spec: search near the defaults
        bounds=np.array([[0.0, 1.0]] * dims),
        seed=seed,
        population_size=popsize,
    )
    while len(candidates) < budget:
        told: list[tuple[np.ndarray, float]] = []
        for _ in range(optimizer.population_size):
            if len(candidates) >= budget:
                break
            x = optimizer.ask()
            candidate = _evaluate(len(candidates), params_from_unit(x, defaults), run, train_base)
            candidates.append(candidate)
            told.append((x, candidate.score))
            if on_candidate is not None:
                on_candidate(candidate)
        if len(told) == optimizer.population_size:
            optimizer.tell(told)
    best = min(candidates + [defaults_train], key=lambda c: c.score)
    best_params = SelectionParams.model_validate(best.params)
    count = holdout_n or n

    def run_holdout(params: SelectionParams, seed_base: int) -> list[dict]:
        return run(params, seed_base, count)

    holdout = _holdout(best_params, defaults, run_holdout, holdout_base)
    settings: dict[str, Any] = {
        "suite": suite.name,
        "planner": planner,
        "n": n,
        "budget": budget,
        "seed": seed,
        "train_seeds": [train_base, train_base + n - 1],
        "holdout_n": count,
        "population_size": popsize,
        "search_space": [d.__dict__ for d in SEARCH_SPACE],
        "score": "-1e4 * success_rate + median ground time (s) of the successes (60 if none)",
        "best_is_defaults": best is defaults_train,
    }
    return TuningResult(candidates, best, defaults_train, holdout, settings)
