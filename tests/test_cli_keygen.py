"""`spibot keygen`: a 32-byte key with mode 0600 that load_key accepts; never a silent overwrite."""

from __future__ import annotations

import stat

from typer.testing import CliRunner

from spibot.cli import app
from spibot.link.keys import load_key

runner = CliRunner()


def test_keygen_writes_a_private_key_that_loads(tmp_path):
    path = tmp_path / "link.key"
    result = runner.invoke(app, ["keygen", "--out", str(path)])
    assert result.exit_code == 0, result.output
    assert str(path) in result.output
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert path.stat().st_size == 32
    key = load_key(path)
    assert key.secret.hex() not in result.output  # the secret is never printed
    assert not key.ephemeral


def test_keygen_refuses_to_overwrite_unless_forced(tmp_path):
    path = tmp_path / "link.key"
    assert runner.invoke(app, ["keygen", "--out", str(path)]).exit_code == 0
    first = path.read_bytes()
    again = runner.invoke(app, ["keygen", "--out", str(path)])
    assert again.exit_code == 2
    assert "already exists" in again.output and "--force" in again.output
    assert len(again.output.strip().splitlines()) == 1
    assert path.read_bytes() == first
    forced = runner.invoke(app, ["keygen", "--out", str(path), "--force"])
    assert forced.exit_code == 0, forced.output
    assert path.read_bytes() != first and stat.S_IMODE(path.stat().st_mode) == 0o600
    assert [p.name for p in tmp_path.iterdir()] == ["link.key"]  # no temporary file left
