"""The link's MAVLink 2 signing key: make it, load it, or use a throw-away one.

A key file holds exactly 32 random bytes (MAVLink 2 secret key, link.md) and must be
readable by its owner only (mode 0600, like an ssh private key). The same file is installed on
the robot's Jetson and on the drone's companion computer (docs/link_security.md). Beside it
lives `KEY.state`, the persisted signing timestamps (`spibot.link.signing_state`).

The secret never appears in a repr, a log, params or an error message.
"""

from __future__ import annotations

import errno
import os
import secrets
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spibot.link.signing_state import SigningState, StateFileError, state_path_for

KEY_BYTES = 32  # MAVLink 2 secret key length (link.md pitfall 6: 32 *bytes*)
KEY_FILE_MODE = 0o600


class KeyFileError(ValueError):
    """A key file cannot be made or used; the message names the file and what to do."""


@dataclass(frozen=True, eq=False)
class LinkKey:
    """A signing secret with the signing state that goes with it (shared by its endpoints)."""

    secret: bytes = field(repr=False)
    path: Path | None = None  # None: ephemeral, nothing persisted
    state: SigningState = field(default_factory=SigningState, repr=False)

    def __post_init__(self) -> None:
        check_secret(self.secret, "the signing key")

    @property
    def ephemeral(self) -> bool:
        return self.path is None

    def __repr__(self) -> str:
        return f"LinkKey({'ephemeral' if self.path is None else str(self.path)})"


def check_secret(secret: object, where: str) -> None:
    """Raise KeyFileError unless `secret` is 32 bytes and not all zero."""
    if not isinstance(secret, bytes):
        raise KeyFileError(f"{where} must be bytes, not {type(secret).__name__}")
    if len(secret) != KEY_BYTES:
        raise KeyFileError(f"{where} holds {len(secret)} bytes; a key is exactly {KEY_BYTES}")
    if not any(secret):
        # an all-zero key means "signing off" in SETUP_SIGNING: never a real key
        raise KeyFileError(f"{where} is all zeros, which MAVLink treats as 'no signing'")


def generate_key(path: Path | str, overwrite: bool = False) -> Path:
    """Write a new random 32-byte key file with mode 0600; refuse to replace one unless asked."""
    path = Path(path)
    if path.is_dir():
        raise KeyFileError(f"{path} is a directory; give the key file's name")
    if not path.parent.is_dir():
        raise KeyFileError(f"cannot write key file {path}: directory {path.parent} does not exist")
    if path.exists() and not overwrite:
        raise KeyFileError(
            f"key file {path} already exists; replacing it cuts off every computer holding the "
            "old key (pass overwrite=True / --force to replace it)"
        )
    secret = secrets.token_bytes(KEY_BYTES)
    # O_EXCL never clobbers a key that appeared meanwhile; a replacement is written beside
    # it and renamed, so a reader never sees a half-written key
    target = path.with_name(f".{path.name}.{secrets.token_hex(4)}.new") if overwrite else path
    try:
        _write_private(target, secret)
        if overwrite:
            os.replace(target, path)
    except FileExistsError:
        raise KeyFileError(f"key file {path} already exists") from None
    except OSError as error:
        if overwrite:
            target.unlink(missing_ok=True)
        raise KeyFileError(f"cannot write key file {path}: {error.strerror}") from None
    return path


def _write_private(path: Path, data: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, KEY_FILE_MODE)
    try:
        os.fchmod(fd, KEY_FILE_MODE)  # exactly 0600, whatever the umask
        if os.write(fd, data) != len(data):
            raise OSError(errno.EIO, "short write")
        os.fsync(fd)
    except OSError:
        os.close(fd)
        path.unlink(missing_ok=True)  # never leave a truncated key behind
        raise
    os.close(fd)


def load_key(path: Path | str) -> LinkKey:
    """The key at `path` with its persisted signing state (`KEY.state`, created on first save)."""
    path = Path(path)
    secret = _read_key_file(path)
    try:
        check_secret(secret, f"key file {path}")
    except KeyFileError as error:
        raise KeyFileError(f"{error} (make one with `spibot keygen --out {path}`)") from None
    try:
        state = SigningState.load(state_path_for(path))
    except StateFileError as error:
        raise KeyFileError(str(error)) from None
    return LinkKey(secret, path, state)


def _read_key_file(path: Path) -> bytes:
    try:
        info = path.stat()
    except FileNotFoundError:
        raise KeyFileError(
            f"no key file at {path} (make one with `spibot keygen --out {path}` and install the "
            "same file on both computers)"
        ) from None
    except OSError as error:
        raise KeyFileError(f"cannot read key file {path}: {error.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise KeyFileError(f"key file {path} is not a regular file")
    mode = stat.S_IMODE(info.st_mode)
    if mode & 0o077:
        raise KeyFileError(
            f"key file {path} is readable or writable by others (mode {mode:04o}); "
            f"run `chmod 600 {path}`"
        )
    if info.st_size != KEY_BYTES:
        raise KeyFileError(
            f"key file {path} holds {info.st_size} bytes; a key is exactly {KEY_BYTES} (make one "
            f"with `spibot keygen --out {path}`)"
        )
    try:
        return path.read_bytes()
    except OSError as error:
        raise KeyFileError(f"cannot read key file {path}: {error.strerror}") from None


def ephemeral_key(rng: np.random.Generator | None = None) -> LinkKey:
    """An in-memory key for one run without a key file; nothing is persisted.

    Pass `rng` only in simulation, so a seeded mission signs the same bytes every run; on a
    real link use None (the OS's cryptographic random source).
    """
    if rng is None:
        secret = secrets.token_bytes(KEY_BYTES)
    else:
        secret = rng.integers(0, 256, size=KEY_BYTES, dtype=np.uint8).tobytes()
        if not any(secret):
            secret = b"\x01" + secret[1:]
    return LinkKey(secret)
