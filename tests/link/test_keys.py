"""Key files (0600, clear errors), the persisted signing state, and timestamps across restarts."""

import json
import os
import stat

import numpy as np
import pytest
from link_fakes import Clock, PipePort
from pymavlink.dialects.v20 import common as mavlink2

from spibot.link.endpoint import EndpointParams, LinkEndpoint
from spibot.link.keys import KeyFileError, LinkKey, ephemeral_key, generate_key, load_key
from spibot.link.signing import LINK_IDS, signing_timestamp
from spibot.link.signing_state import SigningState, StateFileError, state_path_for


def mode(path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_keygen_writes_32_random_bytes_mode_0600(tmp_path):
    a = generate_key(tmp_path / "a.key")
    b = generate_key(tmp_path / "b.key")
    assert mode(a) == 0o600 and mode(b) == 0o600
    assert len(a.read_bytes()) == 32 and a.read_bytes() != b.read_bytes()
    assert load_key(a).secret == a.read_bytes()


def test_keygen_refuses_to_overwrite_unless_asked(tmp_path):
    path = generate_key(tmp_path / "link.key")
    old = path.read_bytes()
    with pytest.raises(KeyFileError, match="already exists"):
        generate_key(path)
    assert path.read_bytes() == old
    generate_key(path, overwrite=True)
    assert path.read_bytes() != old and mode(path) == 0o600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.key"]  # no temp file left


def test_keygen_errors_name_the_file(tmp_path):
    with pytest.raises(KeyFileError, match="does not exist"):
        generate_key(tmp_path / "missing-dir" / "k.key")
    with pytest.raises(KeyFileError, match="is a directory"):
        generate_key(tmp_path)


def test_keygen_mode_ignores_a_permissive_umask(tmp_path):
    old = os.umask(0)
    try:
        path = generate_key(tmp_path / "k.key")
    finally:
        os.umask(old)
    assert mode(path) == 0o600


@pytest.mark.parametrize(
    "content, file_mode, message",
    [
        (None, None, "no key file"),
        (b"short", 0o600, "holds 5 bytes"),
        (b"x" * 33, 0o600, "holds 33 bytes"),
        (bytes(32), 0o600, "all zeros"),
        (b"k" * 32, 0o644, "chmod 600"),
        (b"k" * 32, 0o640, "mode 0640"),
    ],
)
def test_load_key_errors_name_the_file(tmp_path, content, file_mode, message):
    path = tmp_path / "link.key"
    if content is not None:
        path.write_bytes(content)
        path.chmod(file_mode)
    with pytest.raises(KeyFileError, match=message) as info:
        load_key(path)
    assert str(path) in str(info.value)


def test_load_key_rejects_what_is_not_a_readable_file(tmp_path):
    with pytest.raises(KeyFileError, match="not a regular file"):
        load_key(tmp_path)
    if os.geteuid() != 0:  # root reads a 0000 file anyway
        path = tmp_path / "k.key"
        path.write_bytes(b"k" * 32)
        path.chmod(0o000)
        with pytest.raises(KeyFileError, match="cannot read"):
            load_key(path)


def test_the_secret_never_shows_in_a_repr(tmp_path):
    key = load_key(generate_key(tmp_path / "k.key"))
    assert key.secret.hex() not in repr(key) and str(key.secret) not in repr(key)
    assert "k.key" in repr(key)
    assert repr(ephemeral_key()) == "LinkKey(ephemeral)"


def test_ephemeral_key_persists_nothing_and_is_seedable(tmp_path):
    key = ephemeral_key()
    assert key.ephemeral and key.state.path is None
    key.state.note_sent(1, 5)
    key.state.save()
    assert list(tmp_path.iterdir()) == []
    a = ephemeral_key(np.random.default_rng(7))
    b = ephemeral_key(np.random.default_rng(7))
    assert a.secret == b.secret != ephemeral_key().secret


def test_state_round_trip_atomic_and_0600(tmp_path):
    path = tmp_path / "k.key.state"
    state = SigningState(path)
    state.note_sent(1, 100)
    state.note_sent(1, 90)  # never backwards
    state.note_accepted((2, 1, 191), 200)
    assert state.dirty
    state.save()
    assert not state.dirty and mode(path) == 0o600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.key.state"]
    back = SigningState.load(path)
    assert back.tx == {1: 100} and back.rx == {(2, 1, 191): 200}
    assert back.local_timestamp == 200
    assert json.loads(path.read_text())["format"] == "spibot-signing-state/1"


@pytest.mark.parametrize(
    "text",
    [
        "{",
        "[]",
        '{"format": "other", "tx": {}, "rx": {}}',
        '{"format": "spibot-signing-state/1"}',
        '{"format": "spibot-signing-state/1", "tx": {"1": -5}, "rx": {}}',
        '{"format": "spibot-signing-state/1", "tx": {}, "rx": {"1:2": 5}}',
    ],
)
def test_corrupt_state_is_a_clear_error(tmp_path, text):
    key_path = generate_key(tmp_path / "k.key")
    state_path_for(key_path).write_text(text)
    with pytest.raises(KeyFileError, match="k.key.state"):
        load_key(key_path)
    with pytest.raises(StateFileError):
        SigningState.load(state_path_for(key_path))


def sent_timestamps(port: PipePort) -> list[int]:
    rx = mavlink2.MAVLink(None)
    return [
        int.from_bytes(bytes(m.get_msgbuf()[-12:-6]), "little")
        for f in port.sent
        for m in rx.parse_buffer(f)
    ]


def endpoint(key: LinkKey, clock, role="robot", **params):
    port = PipePort()
    port.peer = PipePort()
    p = EndpointParams(**params) if params else None
    return port, LinkEndpoint(port, role, p, key=key, clock=clock)


def test_timestamps_start_at_now_and_grow_by_one_per_frame(tmp_path):
    clock = Clock(5.0)
    port, ep = endpoint(ephemeral_key(), clock)
    for _ in range(3):
        ep.tick(0.0)
        ep._next_heartbeat_t = None  # heartbeat every call
    now = signing_timestamp(clock())
    assert sent_timestamps(port) == [now, now + 1, now + 2]
    clock.t = 6.0  # then ts = max(ts + 1, now)
    ep.tick(1.0)
    assert sent_timestamps(port)[-1] == signing_timestamp(clock())


def test_timestamps_across_restart_never_go_backwards(tmp_path):
    key_path = generate_key(tmp_path / "k.key")
    clock = Clock(1000.0)
    port, ep = endpoint(load_key(key_path), clock)
    for k in range(5):
        ep.send_text(f"boot 1 frame {k}", 0.0)
    ep.close()
    last = sent_timestamps(port)[-1]
    assert load_key(key_path).state.tx[LINK_IDS["robot"]] == last
    clock.t = 0.0  # the clock went back 1000 s (an RTC reset, a sim restarted at its epoch)
    port, ep = endpoint(load_key(key_path), clock)
    ep.send_text("boot 2", 0.0)
    assert sent_timestamps(port) == [last + 1]


def test_state_persisted_at_least_every_period_and_on_close(tmp_path):
    key_path = generate_key(tmp_path / "k.key")
    clock = Clock(0.0)
    key = load_key(key_path)
    port, ep = endpoint(key, clock, signing_persist_period_s=10.0)
    for k in range(31 * 50):  # 31 s at 50 Hz
        t = k * 0.02
        clock.t = t
        ep.tick(t)
    assert ep.stats["state_saves"] == 4  # t = 0, 10, 20, 30 s
    on_disk = load_key(key_path).state.tx[LINK_IDS["robot"]]
    assert on_disk <= key.state.tx[LINK_IDS["robot"]]
    ep.close()
    assert load_key(key_path).state.tx == key.state.tx
    assert ep.stats["state_save_errors"] == 0


def test_a_failing_disk_is_counted_not_raised(tmp_path):
    key_path = generate_key(tmp_path / "k.key")
    key = load_key(key_path)
    key.state.path = tmp_path / "gone" / "k.key.state"  # its directory does not exist
    port, ep = endpoint(key, Clock())
    ep.tick(0.0)
    ep.close()
    assert ep.stats["state_save_errors"] == 2
