"""CLI implementations: one selection decision, the precedence check, and the action sweep.

Called by `spibot select`, `spibot check-weights` and `spibot sweep` (spibot/cli.py).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from spibot.commands.checks import check_number, strict_json
from spibot.config import ConfigError, load_model
from spibot.core.actions import SELECTABLE_ACTIONS, Action
from spibot.core.mission_state import MissionState
from spibot.core.planners import make_planner
from spibot.core.selection import SelectionParams, Selector, state_variables

_BOOL_KEYS = ("mission_started", "landed", "over_target", "unstable")
_FLOAT_KEYS = ("heading_error_rad", "distance_m")
# Physical ranges: a heading error is an angle in [-pi, pi] (docs/architecture.md); the robot
# lands about a metre from the case, so 100 m is far beyond anything it would see.
_FLOAT_RANGES = {"heading_error_rad": (-math.pi, math.pi), "distance_m": (0.0, 100.0)}

# The paper's figure colours: orange stabilizing, yellow aligning, green approaching, blue
# forward approach, dark blue grasping, red retry.
ACTION_COLOURS: dict[str, str] = {
    "idle": "#bdbdbd",
    "stabilizing": "#f28e2b",
    "aligning": "#f1ce2e",
    "approaching": "#59a14f",
    "forward_approaching": "#4e9fe5",
    "grasping": "#1f3b73",
    "retry": "#d62728",
}


def parse_state_json(text: str) -> MissionState:
    """A MissionState from JSON text; anything malformed raises ConfigError saying what."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ConfigError(f"--state-json is not valid JSON: {error}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"--state-json must be a JSON object, not {type(data).__name__}")
    expected = set(_BOOL_KEYS + _FLOAT_KEYS)
    missing = sorted(expected - data.keys())
    unknown = sorted(data.keys() - expected)
    if missing or unknown:
        parts = []
        if missing:
            parts.append(f"missing keys: {', '.join(missing)}")
        if unknown:
            parts.append(f"unknown keys: {', '.join(unknown)}")
        raise ConfigError(f"--state-json: {'; '.join(parts)}")
    for key in _BOOL_KEYS:
        if not isinstance(data[key], bool):
            raise ConfigError(f"--state-json: {key} must be true or false, not {data[key]!r}")
    for key, (lo, hi) in _FLOAT_RANGES.items():
        check_number(data[key], f"--state-json: {key}", lo, hi)
    return MissionState.from_dict(data)


def run_select(state_json: str, planner: str, config_path: Path | None) -> dict[str, Any]:
    """One decision from a fresh planner at t = 0, with its breakdown.

    A fresh fsm whose mission has started is in its first phase (stabilizing) whatever the
    state says; that is the honest answer of a sequential machine with no history.
    """
    state = parse_state_json(state_json)
    params = load_model(SelectionParams, config_path)
    decision = make_planner(planner, params).decide(state, 0.0)
    record = decision.record
    result: dict[str, Any] = {
        "planner": planner,
        "action": decision.action.value,
        "state": state.to_dict(),
    }
    if planner == "affordance":
        for key in ("state_vars", "affordances", "g", "priorities", "params"):
            result[key] = record[key]
        if "hysteresis_bonus_for" in record:
            result["hysteresis_bonus_for"] = record["hysteresis_bonus_for"]
    else:
        result["state_vars"] = state_variables(state, params)
        result["params"] = params.report()
        result["record"] = record
    return result


def run_check_weights(config_path: Path | None) -> bool:
    """Check the precedence spec over a dense grid; print margin and violations."""
    from rich.console import Console
    from rich.table import Table

    from spibot.core.precedence import SPEC, check_precedence, interpretation

    params = load_model(SelectionParams, config_path)
    result = check_precedence(params)
    console = Console(highlight=False)
    phys = interpretation(params)
    console.print(
        f"precedence check over {result.n_states} states "
        f"({result.n_specified} specified, the rest don't-care); "
        f"C_a={params.C_a} C_d={params.C_d} T_d={params.T_d_m} m D={params.D_m} m "
        f"hysteresis={params.hysteresis}"
    )
    console.print(
        f"aligned: s_a >= {SPEC.aligned_s_a} (theta*d <= {phys['aligned_lateral_miss_max_m']:.4f} m); "
        f"badly aligned: s_a <= {SPEC.badly_aligned_s_a} or theta*d >= "
        f"{phys['badly_aligned_lateral_miss_min_m']:.4f} m; near: s_d >= {SPEC.near_s_d} "
        f"(|d-T_d| <= {phys['near_offset_max_m']:.3f} m) or d <= T_d; far: s_d <= "
        f"{SPEC.far_s_d} or d >= {SPEC.start_far_m} m"
    )
    table = Table(title="margin per clause (required priority - best other)")
    table.add_column("clause")
    table.add_column("min margin", justify="right")
    for name, margin in result.clause_margins.items():
        table.add_row(name, f"{margin:.5f}")
    console.print(table)
    console.print(f"overall margin: {result.margin:.5f}")
    if result.ok:
        console.print("OK: every specified state selects the specified action.")
        return True
    vt = Table(title=f"{result.n_violations} violations")
    for col in ("clause", "theta deg", "d m", "l", "o", "u", "required", "chosen", "margin"):
        vt.add_column(col)
    for v in result.violations:
        vt.add_row(
            v.clause,
            f"{math.degrees(v.theta_rad):.2f}",
            f"{v.d_m:.3f}",
            str(int(v.landed)),
            str(int(v.over_target)),
            str(int(v.unstable)),
            v.required,
            v.chosen,
            f"{v.margin:.5f}",
        )
    console.print(vt)
    if result.n_violations > len(result.violations):
        console.print(f"... and {result.n_violations - len(result.violations)} more")
    console.print(f"FAILED: {result.n_violations} specified states select the wrong action.")
    return False


def _winner_grid(selector: Selector, thetas: np.ndarray, dists: np.ndarray) -> np.ndarray:
    """Index into SELECTABLE_ACTIONS of the action chosen (landed, not over, stable)."""
    index = {a: i for i, a in enumerate(SELECTABLE_ACTIONS)}
    out = np.empty((len(dists), len(thetas)), dtype=int)
    for i, d in enumerate(dists):
        for j, th in enumerate(thetas):
            action, _ = selector.select(MissionState(True, True, float(th), float(d), False, False))
            out[i, j] = index[action]
    return out


def _landmarks(selector: Selector) -> dict[str, float | None]:
    """Where the winner changes along the two cuts a reader cares about."""
    dists = np.linspace(2.0, 0.0, 2001)
    fwd_start = None
    for d in dists:
        a, _ = selector.select(MissionState(True, True, 0.0, float(d), False, False))
        if a == Action.FORWARD_APPROACHING:
            fwd_start = float(d)
            break
    align_deg = {}
    for d in (0.25, 0.5, 1.0, 1.5):
        found = None
        for th in np.linspace(0.0, math.pi, 36001):
            a, _ = selector.select(MissionState(True, True, float(th), d, False, False))
            if a == Action.ALIGNING:
                found = round(math.degrees(float(th)), 3)
                break
        align_deg[f"aligning_from_deg_at_{d}m"] = found
    return {"forward_approach_from_m_at_zero_heading": fwd_start, **align_deg}


def _draw_sweep_panel(ax, th, dists, grid, title, params, cmap, norm, miss_edges) -> None:
    """One panel: the winning action over |heading error| x distance, with the spec's lines."""
    from spibot.core.precedence import SPEC

    deg = np.degrees(th)
    ax.pcolormesh(deg, dists, grid, cmap=cmap, norm=norm, shading="nearest")
    ax.axhline(params.T_d_m, color="k", lw=1.5, ls="--")
    ax.text(deg[-1], params.T_d_m, f" T_d = {params.T_d_m} m", va="bottom", ha="right")
    ax.axhline(SPEC.start_far_m, color="k", lw=0.8, ls=":")
    ax.text(
        deg[-1], SPEC.start_far_m, f"far from {SPEC.start_far_m} m (spec) ", va="bottom", ha="right"
    )
    d_line = np.linspace(0.02, 2.0, 400)
    for miss, label, ls in miss_edges:
        th_line = np.degrees(miss / d_line)
        ok = th_line <= deg[-1]
        ax.plot(th_line[ok], d_line[ok], color="k", lw=1, ls=ls, label=label)
    ax.set_xlim(deg[0], deg[-1])
    ax.set_ylim(0, 2)
    ax.set_xlabel("|heading error| (deg)")
    ax.set_ylabel("distance to target d (m)")
    ax.set_title(title)


def _plot_sweep(png: Path, params: SelectionParams, dists, th_full, th_zoom, full, zoom) -> None:
    """sweep.png: the full and the zoomed winner maps side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    from spibot.core.precedence import SPEC, lateral_miss_at_s_a

    names = [a.value for a in SELECTABLE_ACTIONS]
    cmap = ListedColormap([ACTION_COLOURS[n] for n in names])
    norm = BoundaryNorm(np.arange(-0.5, len(names) + 0.5), cmap.N)
    miss_edges = (
        (lateral_miss_at_s_a(SPEC.aligned_s_a, params), "s_a = 0.9 (aligned)", ":"),
        (lateral_miss_at_s_a(SPEC.badly_aligned_s_a, params), "s_a = 0.5 (badly aligned)", "-."),
    )
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.6), constrained_layout=True)
    for ax, th, grid, title in (
        (axes[0], th_full, full, "heading error 0-180 deg"),
        (axes[1], th_zoom, zoom, "zoom: heading error 0-12 deg"),
    ):
        _draw_sweep_panel(ax, th, dists, grid, title, params, cmap, norm, miss_edges)
    present = sorted({int(v) for v in np.unique(np.r_[full.ravel(), zoom.ravel()])})
    handles = [Patch(color=ACTION_COLOURS[names[i]], label=names[i]) for i in present]
    handles += axes[1].get_legend_handles_labels()[0]
    axes[1].legend(handles=handles, loc="upper right", framealpha=0.9, fontsize=9)
    fig.suptitle(
        "Action chosen by argmax g_i alpha_i (mission started, landed, not over target, stable)\n"
        f"C_a={params.C_a}, C_d={params.C_d}/m, T_d={params.T_d_m} m, D={params.D_m} m, "
        + ", ".join(f"g_{n[:5]}={params.g[n]:.4g}" for n in names)
    )
    fig.savefig(png, dpi=120)
    plt.close(fig)


def run_sweep(out_dir: Path, config_path: Path | None) -> dict[str, Any]:
    """Picture and JSON of the winning action over heading error x distance."""
    params = load_model(SelectionParams, config_path)
    selector = Selector(params)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dists = np.linspace(0.0, 2.0, 201)
    th_full = np.linspace(0.0, math.pi, 181)
    th_zoom = np.radians(np.linspace(0.0, 12.0, 121))
    full = _winner_grid(selector, th_full, dists)
    zoom = _winner_grid(selector, th_zoom, dists)
    names = [a.value for a in SELECTABLE_ACTIONS]
    png = out_dir / "sweep.png"
    _plot_sweep(png, params, dists, th_full, th_zoom, full, zoom)
    marks = _landmarks(selector)
    payload = {
        "params": params.report(),
        "actions": names,
        "conditions": {
            "mission_started": True,
            "landed": True,
            "over_target": False,
            "unstable": False,
        },
        "distance_m": dists.tolist(),
        "full": {"heading_error_rad": th_full.tolist(), "winner": full.tolist()},
        "zoom": {"heading_error_rad": th_zoom.tolist(), "winner": zoom.tolist()},
        "fraction": {names[i]: float(np.mean(full == i)) for i in range(len(names))},
        "landmarks": marks,
    }
    js = out_dir / "sweep.json"
    js.write_text(strict_json(payload, "the sweep"))
    print(f"wrote {png}")
    print(f"wrote {js}")
    for key, value in marks.items():
        print(f"  {key}: {value}")
    return {"png": str(png), "json": str(js), "landmarks": marks}
