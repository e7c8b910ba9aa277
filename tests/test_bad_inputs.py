"""Bad inputs to every command: exit code 2, one message naming the option or field, no traceback.

One table: bad numeric options (negative, zero, inf, nan, huge, not a number), bad names
(planner, scenario, terrain, suite, backend), bad output paths (a file where a directory goes,
a directory where a file goes, a file in the middle of the path), bad config files (not UTF-8,
not YAML, not a mapping, unknown field, inf/nan/bool/out-of-range numbers, missing), bad
--state-json values, bad intruder files and bad key files. Every one must be refused before
any simulation starts: the simulation entry points are replaced by a tripwire here.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from spibot.cli import app

runner = CliRunner()
ROOT = os.geteuid() == 0  # root writes anywhere: the unwritable-directory case cannot happen

STATE = (
    '{{"mission_started": true, "landed": true, "heading_error_rad": {h}, '
    '"distance_m": {d}, "over_target": false, "unstable": false}}'
)
GOOD_INTRUDER = '{"t": 1.0, "to": "robot", "hex": "fd00"}'
BIG_G = (
    "g: {stabilizing: 1e308, aligning: 1e308, approaching: 1e308, forward_approaching: 1e308, "
    "grasping: 1e308, retry: 1e308}\n"
)

# name -> file content (str: UTF-8 text, bytes: raw); written once per test into {dir}
FILES: dict[str, str | bytes] = {
    "afile": "just a file\n",
    "latin1.yaml": "max_sim_time_s: 30 # d\xe9j\xe0 vu\n".encode("latin-1"),
    "notyaml.yaml": "a: [1, 2\n",
    "list.yaml": "- 1\n- 2\n",
    "unknown.yaml": "nonsense_field: 1\n",
    "hover_inf.yaml": "drone:\n  hover_altitude_m: .inf\n",
    "latency_inf.yaml": "link:\n  latency_max_s: .inf\n",
    "ca_nan.yaml": "selection:\n  C_a: .nan\n",
    "loss_bool.yaml": "link:\n  loss_good: true\n",
    "loss_range.yaml": "link:\n  loss_good: 2.0\n",
    "maxtime_neg.yaml": "max_sim_time_s: -1\n",
    "sel_ca_inf.yaml": "C_a: .inf\n",
    "sel_big_g.yaml": BIG_G,
    "sel_list.yaml": "[1, 2]\n",
    "sel_unknown.yaml": "C_x: 1\n",
    "sel_bool.yaml": "hysteresis: true\n",
    "sel_td_range.yaml": "T_d_m: 3.0\n",
    "gait_unknown.yaml": "stride_banana: 1\n",
    "gait_inf.yaml": "period_s: .inf\n",
    "suite_bad_scenario.yaml": "name: x\nentries:\n  - scenario: moon\n",
    "suite_list.yaml": "- scenario: flat\n",
    "suite_huge_n.yaml": "name: x\ndefault_n: 1000000000\nentries:\n  - scenario: flat\n",
    "suite_bad_weight.yaml": "name: x\nentries:\n  - scenario: flat\n    weight: .nan\n",
    "i_badjson.jsonl": "{not json\n",
    "i_notobject.jsonl": GOOD_INTRUDER + "\n[1, 2]\n",
    "i_missing.jsonl": '{"t": 1.0, "to": "robot"}\n',
    "i_unknown.jsonl": '{"t": 1.0, "to": "robot", "hex": "fd", "rssi": 3}\n',
    "i_negative_t.jsonl": '{"t": -1, "to": "robot", "hex": "fd00"}\n',
    "i_inf_t.jsonl": '{"t": Infinity, "to": "robot", "hex": "fd00"}\n',
    "i_bool_t.jsonl": '{"t": true, "to": "robot", "hex": "fd00"}\n',
    "i_bad_to.jsonl": '{"t": 1.0, "to": "autopilot", "hex": "fd00"}\n',
    "i_odd_hex.jsonl": '{"t": 1.0, "to": "drone", "hex": "fd0"}\n',
    "i_not_hex.jsonl": '{"t": 1.0, "to": "drone", "hex": "zz"}\n',
    "i_latin1.jsonl": '{"t": 1.0, "to": "drone", "hex": "fd"} \xe9\n'.encode("latin-1"),
    "short.key": b"\x01" * 16,
    "zero.key": b"\x00" * 32,
    "open.key": b"\x01" * 32,
    "good.key": b"\x02" * 32,
    "badstate.key": b"\x03" * 32,
    "badstate.key.state": "{not json",
}
MODES = {"short.key": 0o600, "zero.key": 0o600, "open.key": 0o644, "good.key": 0o600}
MODES["badstate.key"] = 0o600

M = ["mission", "--out", "{dir}/out"]  # a mission whose --out is fine
INTRUDER = [*M, "--intruder"]
S = ["select", "--state-json"]
OK_STATE = STATE.format(h=0.4, d=0.9)
K = ["robot", "--log-dir", "{dir}/logs", "--link-key"]
X = ["export-model", "--scenario", "flat", "--out"]
# (id, argv with {dir} for the folder of FILES, text the message must contain)
CASES: list[tuple[str, list[str], str]] = [
    # numeric options
    ("walk-seconds-negative", ["walk", "--seconds", "-1"], "--seconds"),
    ("walk-seconds-zero", ["walk", "--seconds", "0"], "--seconds"),
    ("walk-seconds-inf", ["walk", "--seconds", "inf"], "--seconds"),
    ("walk-seconds-nan", ["walk", "--seconds", "nan"], "--seconds"),
    ("walk-seconds-huge", ["walk", "--seconds", "1e9"], "--seconds"),
    ("walk-seconds-text", ["walk", "--seconds", "abc"], "--seconds"),
    ("walk-v-nan", ["walk", "--v", "nan"], "--v"),
    ("walk-v-inf", ["walk", "--v", "-inf"], "--v"),
    ("walk-v-too-fast", ["walk", "--v", "5"], "--v"),
    ("walk-omega-nan", ["walk", "--omega", "nan"], "--omega"),
    ("walk-omega-huge", ["walk", "--omega", "-100"], "--omega"),
    ("walk-seed-negative", ["walk", "--seed", "-1"], "--seed"),
    ("mission-seed-negative", [*M, "--seed", "-1"], "--seed"),
    ("mission-seed-float", [*M, "--seed", "1e3"], "--seed"),
    ("mission-seed-huge", [*M, "--seed", "99999999999999999999"], "--seed"),
    ("demo-seed-negative", ["demo", "--out", "{dir}/d", "--seed", "-2"], "--seed"),
    ("export-seed-negative", [*X, "{dir}/s.xml", "--seed", "-5"], "--seed"),
    ("campaign-n-zero", ["campaign", "--n", "0", "--out", "{dir}/c"], "--n"),
    ("campaign-n-huge", ["campaign", "--n", "1000000000", "--out", "{dir}/c"], "--n"),
    ("campaign-n-float", ["campaign", "--n", "1e9", "--out", "{dir}/c"], "--n"),
    ("campaign-workers-zero", ["campaign", "--workers", "0", "--out", "{dir}/c"], "--workers"),
    ("campaign-workers-huge", ["campaign", "--workers", "99999"], "--workers"),
    ("campaign-seed-base-negative", ["campaign", "--seed-base", "-1"], "--seed-base"),
    ("bench-rtf-runs-two", ["bench", "--rtf-runs", "2", "--out", "{dir}/b"], "--rtf-runs"),
    ("bench-throughput-zero", ["bench", "--throughput-missions", "0"], "--throughput-missions"),
    ("robot-seconds-negative", [*K, "{dir}/good.key", "--seconds", "-1"], "--seconds"),
    ("robot-seconds-nan", [*K, "{dir}/good.key", "--seconds", "nan"], "--seconds"),
    ("robot-no-key", ["robot", "--log-dir", "{dir}/logs"], "--link-key"),
    # names
    ("mission-planner", [*M, "--planner", "magic"], "--planner"),
    ("mission-scenario", [*M, "--scenario", "moon"], "moon"),
    ("select-planner", [*S, OK_STATE, "--planner", "magic"], "--planner"),
    ("campaign-planner", ["campaign", "--planner", "magic"], "--planner"),
    ("campaign-backend", ["campaign", "--backend", "slurm"], "--backend"),
    ("robot-planner", [*K, "{dir}/good.key", "--planner", "magic"], "--planner"),
    ("export-scenario", ["export-model", "--scenario", "moon", "--out", "{dir}/m.xml"], "moon"),
    ("walk-terrain", ["walk", "--terrain", "moon"], "moon"),
    ("campaign-suite-name", ["campaign", "--suite", "nosuch", "--out", "{dir}/c"], "nosuch"),
    ("campaign-suite-scenario", ["campaign", "--suite", "{dir}/suite_bad_scenario.yaml"], "moon"),
    ("campaign-suite-list", ["campaign", "--suite", "{dir}/suite_list.yaml"], "mapping"),
    ("campaign-suite-huge-n", ["campaign", "--suite", "{dir}/suite_huge_n.yaml"], "default_n"),
    ("campaign-suite-nan", ["campaign", "--suite", "{dir}/suite_bad_weight.yaml"], "weight"),
    # output paths
    ("mission-out-file", ["mission", "--out", "{dir}/afile"], "--out"),
    # pseudo file systems: refused even as root (os.access alone says yes to root)
    ("mission-out-proc", ["mission", "--out", "/proc/spibot-nope"], "--out"),
    ("sweep-out-proc", ["sweep", "--out", "/proc/spibot-nope"], "--out"),
    ("export-out-proc", ["export-model", "--scenario", "flat", "--out", "/proc/x.xml"], "--out"),
    ("campaign-out-sys", ["campaign", "--suite", "smoke", "--out", "/sys/spibot-nope"], "--out"),
    ("mission-out-below-file", ["mission", "--out", "{dir}/afile/run"], "--out"),
    ("demo-out-file", ["demo", "--out", "{dir}/afile"], "--out"),
    ("campaign-out-file", ["campaign", "--out", "{dir}/afile"], "--out"),
    ("sweep-out-file", ["sweep", "--out", "{dir}/afile"], "--out"),
    ("bench-out-file", ["bench", "--out", "{dir}/afile"], "--out"),
    ("export-out-below-file", [*X, "{dir}/afile/scene.xml"], "--out"),
    ("export-out-dir-named-xml", [*X, "{dir}/adir.xml"], "--out"),
    ("export-out-dir-is-file", [*X, "{dir}/afile"], "--out"),
    ("keygen-out-dir", ["keygen", "--out", "{dir}"], "--out"),
    ("keygen-out-exists", ["keygen", "--out", "{dir}/good.key"], "already exists"),
    ("keygen-out-below-file", ["keygen", "--out", "{dir}/afile/link.key"], "--out"),
    ("keygen-no-parent", ["keygen", "--out", "{dir}/nowhere/link.key"], "does not exist"),
    ("robot-log-dir-file", ["robot", "--log-dir", "{dir}/afile", "--link-key", "k"], "--log-dir"),
    # mission config files
    ("config-not-utf8", [*M, "--config", "{dir}/latin1.yaml"], "UTF-8"),
    ("config-not-yaml", [*M, "--config", "{dir}/notyaml.yaml"], "not valid YAML"),
    ("config-not-mapping", [*M, "--config", "{dir}/list.yaml"], "mapping"),
    ("config-unknown-field", [*M, "--config", "{dir}/unknown.yaml"], "nonsense_field"),
    ("config-hover-inf", [*M, "--config", "{dir}/hover_inf.yaml"], "drone.hover_altitude_m"),
    ("config-latency-inf", [*M, "--config", "{dir}/latency_inf.yaml"], "link.latency_max_s"),
    ("config-nan", [*M, "--config", "{dir}/ca_nan.yaml"], "selection.C_a"),
    ("config-bool", [*M, "--config", "{dir}/loss_bool.yaml"], "link.loss_good"),
    ("config-out-of-range", [*M, "--config", "{dir}/loss_range.yaml"], "link.loss_good"),
    ("config-negative-time", [*M, "--config", "{dir}/maxtime_neg.yaml"], "max_sim_time_s"),
    ("config-missing", [*M, "--config", "{dir}/nosuch.yaml"], "cannot read"),
    ("config-directory", [*M, "--config", "{dir}"], "cannot read"),
    ("demo-has-no-config", ["demo", "--config", "{dir}/unknown.yaml"], "--config"),
    # config files of the other commands
    ("select-config-inf", [*S, OK_STATE, "--config", "{dir}/sel_ca_inf.yaml"], "C_a"),
    ("select-config-overflow", [*S, OK_STATE, "--config", "{dir}/sel_big_g.yaml"], "g weights"),
    ("select-config-bool", [*S, OK_STATE, "--config", "{dir}/sel_bool.yaml"], "hysteresis"),
    ("check-weights-list", ["check-weights", "--config", "{dir}/sel_list.yaml"], "mapping"),
    ("check-weights-range", ["check-weights", "--config", "{dir}/sel_td_range.yaml"], "T_d_m"),
    ("sweep-unknown", ["sweep", "--out", "{dir}/sw", "--config", "{dir}/sel_unknown.yaml"], "C_x"),
    ("sweep-not-utf8", ["sweep", "--config", "{dir}/latin1.yaml"], "UTF-8"),
    ("campaign-config-bool", ["campaign", "--config", "{dir}/loss_bool.yaml"], "link.loss_good"),
    ("campaign-config-yaml", ["campaign", "--config", "{dir}/notyaml.yaml"], "not valid YAML"),
    ("walk-config-unknown", ["walk", "--config", "{dir}/gait_unknown.yaml"], "stride_banana"),
    ("walk-config-inf", ["walk", "--config", "{dir}/gait_inf.yaml"], "period_s"),
    # --state-json values
    ("state-heading-huge", [*S, STATE.format(h=1e308, d=0.9)], "heading_error_rad"),
    ("state-heading-nan", [*S, STATE.format(h="NaN", d=0.9)], "heading_error_rad"),
    ("state-heading-bool", [*S, STATE.format(h="true", d=0.9)], "heading_error_rad"),
    ("state-heading-4rad", [*S, STATE.format(h=4.0, d=0.9)], "heading_error_rad"),
    ("state-distance-inf", [*S, STATE.format(h=0.1, d="Infinity")], "distance_m"),
    ("state-distance-overflow", [*S, STATE.format(h=0.1, d="1e400")], "distance_m"),
    ("state-distance-far", [*S, STATE.format(h=0.1, d=1000)], "distance_m"),
    ("state-distance-bigint", [*S, STATE.format(h=0.1, d="9" * 400)], "distance_m"),
    # intruder files
    ("intruder-bad-json", [*INTRUDER, "{dir}/i_badjson.jsonl"], "i_badjson.jsonl:1"),
    ("intruder-not-object", [*INTRUDER, "{dir}/i_notobject.jsonl"], "i_notobject.jsonl:2"),
    ("intruder-missing-key", [*INTRUDER, "{dir}/i_missing.jsonl"], "missing key"),
    ("intruder-unknown-key", [*INTRUDER, "{dir}/i_unknown.jsonl"], "rssi"),
    ("intruder-negative-t", [*INTRUDER, "{dir}/i_negative_t.jsonl"], '"t"'),
    ("intruder-inf-t", [*INTRUDER, "{dir}/i_inf_t.jsonl"], '"t"'),
    ("intruder-bool-t", [*INTRUDER, "{dir}/i_bool_t.jsonl"], '"t"'),
    ("intruder-bad-to", [*INTRUDER, "{dir}/i_bad_to.jsonl"], '"to"'),
    ("intruder-odd-hex", [*INTRUDER, "{dir}/i_odd_hex.jsonl"], '"hex"'),
    ("intruder-not-hex", [*INTRUDER, "{dir}/i_not_hex.jsonl"], '"hex"'),
    ("intruder-missing", [*INTRUDER, "{dir}/nosuch.jsonl"], "nosuch.jsonl"),
    ("intruder-not-utf8", [*INTRUDER, "{dir}/i_latin1.jsonl"], "i_latin1.jsonl"),
    # key files
    ("mission-key-missing", [*M, "--link-key", "{dir}/nosuch.key"], "spibot keygen"),
    ("mission-key-short", [*M, "--link-key", "{dir}/short.key"], "16 bytes"),
    ("mission-key-zero", [*M, "--link-key", "{dir}/zero.key"], "all zeros"),
    ("mission-key-open", [*M, "--link-key", "{dir}/open.key"], "chmod 600"),
    ("mission-key-directory", [*M, "--link-key", "{dir}"], "not a regular file"),
    ("mission-key-bad-state", [*M, "--link-key", "{dir}/badstate.key"], "badstate.key.state"),
    ("demo-key-missing", ["demo", "--out", "{dir}/d", "--link-key", "{dir}/no.key"], "no.key"),
    ("robot-key-short", [*K, "{dir}/short.key"], "16 bytes"),
    ("robot-key-open", [*K, "{dir}/open.key"], "chmod 600"),
]


@pytest.fixture
def bad_files(tmp_path: Path) -> Path:
    for name, content in FILES.items():
        path = tmp_path / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
        if name in MODES:
            path.chmod(MODES[name])
    (tmp_path / "adir.xml").mkdir()
    return tmp_path


class SimulationStarted(AssertionError):
    """A bad input got past the checks: it must be refused before any simulation runs."""


def _tripwire(*_args, **_kwargs):
    raise SimulationStarted("a simulation (or the hardware loop) started")


@pytest.fixture(autouse=True)
def no_simulation(monkeypatch):
    import mujoco

    import spibot.experiments.bench as bench
    import spibot.experiments.campaign as campaign
    import spibot.robot.onboard as onboard
    import spibot.sim.world as world

    monkeypatch.setattr(world.SimWorld, "__init__", _tripwire)
    monkeypatch.setattr(mujoco, "MjData", _tripwire)
    monkeypatch.setattr(campaign, "run_jobs", _tripwire)
    monkeypatch.setattr(bench, "run_bench", _tripwire)
    monkeypatch.setattr(onboard, "run_onboard", _tripwire)


def test_the_table_is_large_and_covers_every_command():
    assert len(CASES) >= 60
    assert len({name for name, _, _ in CASES}) == len(CASES)
    commands = {argv[0] for _, argv, _ in CASES}
    assert commands >= {"walk", "mission", "demo", "campaign", "bench", "robot", "select"}
    assert commands >= {"check-weights", "sweep", "export-model", "keygen"}


@pytest.mark.parametrize(("argv", "needle"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_exits_2_with_one_clear_message(bad_files, argv, needle):
    args = [a.replace("{dir}", str(bad_files)) for a in argv]
    result = runner.invoke(app, args)
    output = result.output
    assert result.exit_code == 2, (result.exit_code, output, result.exception)
    assert needle.replace("{dir}", str(bad_files)) in output, output
    assert "Traceback" not in output
    assert 0 < len(output.strip().splitlines()) <= 10, output  # one message, not a dump


@pytest.mark.skipif(ROOT, reason="root may write into any directory")
def test_an_unwritable_output_directory_is_refused_up_front(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        result = runner.invoke(app, ["mission", "--out", str(locked / "run")])
    finally:
        locked.chmod(0o700)
    assert result.exit_code == 2 and "not writable" in result.output
    assert "--out" in result.output
