"""`spibot select`, `check-weights` and `sweep` through the real typer app."""

import json

import pytest
from typer.testing import CliRunner

from spibot.cli import app

runner = CliRunner()
STATE = {
    "mission_started": True,
    "landed": True,
    "heading_error_rad": 0.01,
    "distance_m": 1.0,
    "over_target": False,
    "unstable": False,
}


def test_select_prints_the_breakdown_as_json():
    res = runner.invoke(app, ["select", "--state-json", json.dumps(STATE)])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["planner"] == "affordance"
    assert out["action"] == "approaching"
    assert set(out["state_vars"]) == {"m", "l", "a", "d", "o", "u"}
    assert set(out["affordances"]) == set(out["priorities"]) == set(out["g"])
    assert len(out["priorities"]) == 6
    for key in ("C_a", "C_d", "T_d_m", "D_m", "g", "tilt_threshold_rad"):
        assert key in out["params"]


@pytest.mark.parametrize("planner, action", [("fsm", "stabilizing"), ("bt", "approaching")])
def test_select_with_baselines(planner, action):
    res = runner.invoke(app, ["select", "--state-json", json.dumps(STATE), "--planner", planner])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["action"] == action and out["planner"] == planner
    assert out["record"]["planner"] == planner
    assert set(out["state_vars"]) == {"m", "l", "a", "d", "o", "u"}


@pytest.mark.parametrize(
    "text, words",
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "JSON object"),
        (json.dumps({k: v for k, v in STATE.items() if k != "landed"}), "landed"),
        (json.dumps({**STATE, "landed": "yes"}), "landed"),
        (json.dumps({**STATE, "distance_m": "far"}), "distance_m"),
        (json.dumps({**STATE, "distance_m": -1}), "distance_m"),
        (json.dumps({**STATE, "speed": 1}), "speed"),
    ],
)
def test_select_rejects_bad_state_json(text, words):
    res = runner.invoke(app, ["select", "--state-json", text])
    assert res.exit_code != 0
    assert words in res.output
    assert "Traceback" not in res.output


def test_select_bad_config_names_the_field(tmp_path):
    cfg = tmp_path / "sel.yaml"
    cfg.write_text("T_d_m: 3\n")
    res = runner.invoke(app, ["select", "--state-json", json.dumps(STATE), "--config", str(cfg)])
    assert res.exit_code != 0
    assert "T_d_m" in res.output


def test_check_weights_passes_on_defaults_and_fails_on_a_violating_config(tmp_path):
    res = runner.invoke(app, ["check-weights"])
    assert res.exit_code == 0, res.output
    assert "overall margin" in res.output
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(
        "g: {stabilizing: 1, aligning: 1, approaching: 1, forward_approaching: 1, "
        "grasping: 1, retry: 1}\n"
    )
    res = runner.invoke(app, ["check-weights", "--config", str(cfg)])
    assert res.exit_code == 1
    assert "violations" in res.output


def test_sweep_writes_picture_and_json(tmp_path):
    res = runner.invoke(app, ["sweep", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    png = tmp_path / "sweep.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads((tmp_path / "sweep.json").read_text())
    assert len(data["full"]["winner"]) == len(data["distance_m"])
    assert data["landmarks"]["forward_approach_from_m_at_zero_heading"] > data["params"]["T_d_m"]
    assert str(png) in res.output
