"""Authenticated team messages: a tag on every message, by HMAC-SHA256 under the team's key.

DDS Security is not in the Fast DDS of the Jazzy wheels, so the team signs its own
traffic, at the application level: a message ends in a sequence number (that grows with
every message its sender sends) and a 32-byte tag, HMAC-SHA256 under the team's key of
the topic's name and every byte of the message before the tag (its serialized form,
the 4-byte encapsulation left out). A message whose tag does not match was forged or
altered; one whose sequence number is not above its sender's last is a replay (or came
out of order). The content stays readable (``choirbot topic echo``, bags): the tag
proves who sent it, it hides nothing.

The key is a file of 64 hexadecimal digits that only its owner may read (as ssh's keys):
the runner writes one for each run (:func:`new_key_file`) and names it to its processes
in :data:`KEY_FILE_VARIABLE`; agents on other machines are given a copy. No rclpy here.
"""

from __future__ import annotations

import fcntl
import hashlib
import hmac
import os
import secrets
import shutil
import stat
import tempfile
import time
from pathlib import Path

from choirbot.errors import ChoirbotError

#: The environment variable that names the team's key file to a run's processes.
KEY_FILE_VARIABLE = "CHOIRBOT_TEAM_KEY_FILE"
KEY_BYTES = 32
TAG_BYTES = 32
#: The trailer every authenticated message ends in: a uint64 sequence number, then the tag.
TRAILER_BYTES = 8 + TAG_BYTES
#: Longer messages are dropped before their tag is computed, so that a flood of big ones
#: costs a bounded time each (a neighbour's data are a few numbers).
MAX_MESSAGE_BYTES = 64 * 1024
UNSIGNED = bytes(TAG_BYTES)
#: The encapsulation every team message starts with (CDR, little endian): the byte
#: order is not under the tag, so a message in any other is dropped unread.
LITTLE_ENDIAN_CDR = b"\x00\x01"

# Why a message was rejected (the counts' keys in metrics.json):
UNSIGNED_REASON = "unsigned"
FORGED = "forged or altered"
REPLAYED = "replayed or reordered"
OVERSIZED = "oversized"
MALFORMED = "malformed"


class KeyFileError(ChoirbotError, ValueError):
    """Raised for a key file that cannot be used (named for the user, never with the key)."""


KEY_FOLDER_PREFIX = "choirbot-key-"
#: A key folder without a lock is only being made, unless older than this (seconds).
STALE_UNLOCKED_S = 3600.0
#: Each key folder's lock, held by the process that made it while the key is in use.
_LOCKS: dict[Path, int] = {}


def new_key_file() -> Path:
    """A fresh team key in a file of a new private folder (mode 0700, the file 0600),
    outside any results folder: it is never written into a run's results or bags.

    The folder is locked while the key is in use, so that the keys of a run killed
    before it could remove them (SIGKILL) are removed by the next: nothing is left. Its
    name holds the maker's pid (:func:`key_folders_of`).
    """
    remove_stale_key_files()
    folder = Path(tempfile.mkdtemp(prefix=f"{KEY_FOLDER_PREFIX}{os.getpid()}-"))
    lock = os.open(folder / "lock", os.O_WRONLY | os.O_CREAT, 0o600)  # not inherited by children (PEP 446)
    fcntl.flock(lock, fcntl.LOCK_EX)
    _LOCKS[folder] = lock
    path = folder / "team.key"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as stream:
        stream.write(secrets.token_hex(KEY_BYTES) + "\n")
    return path


def remove_key_file(path: Path) -> None:
    """Remove a key file of :func:`new_key_file` and its folder."""
    path.unlink(missing_ok=True)
    (path.parent / "lock").unlink(missing_ok=True)
    lock = _LOCKS.pop(path.parent, None)
    if lock is not None:
        os.close(lock)
    try:
        path.parent.rmdir()
    except OSError:
        pass


def key_folders_of(pid: int) -> list[Path]:
    """The key folders process ``pid`` made (:func:`new_key_file`) that are still there."""
    return sorted(Path(tempfile.gettempdir()).glob(f"{KEY_FOLDER_PREFIX}{pid}-*"))


def remove_stale_key_files() -> list[Path]:
    """Remove the key folders of :func:`new_key_file` whose maker has gone without
    removing them (nobody holds their lock); return them."""
    stale = []
    for folder in Path(tempfile.gettempdir()).glob(f"{KEY_FOLDER_PREFIX}*"):
        try:
            lock = os.open(folder / "lock", os.O_WRONLY)
        except OSError:  # made before locks, or half made, or being removed by its maker: by its age only
            try:
                if time.time() - folder.stat().st_mtime < STALE_UNLOCKED_S:
                    continue
            except FileNotFoundError:
                continue  # removed meanwhile, by its maker (another run ending as this one starts)
        else:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                continue  # in use
            finally:
                os.close(lock)
        shutil.rmtree(folder, ignore_errors=True)
        stale.append(folder)
    return stale


def read_key_file(path: str | Path) -> bytes:
    """The key in ``path``, checked: a regular file of this user's that nobody else may
    read or write, holding 64 hexadecimal digits.

    :raises KeyFileError: naming the file and what is wrong with it (never its content).
    """
    path = Path(path)
    try:
        info = path.stat()
    except OSError as exc:
        raise KeyFileError(f"team key file {path}: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise KeyFileError(f"team key file {path} is not a regular file")
    if info.st_mode & 0o077:
        mode = stat.filemode(info.st_mode)
        raise KeyFileError(f"team key file {path} may be read or written by others ({mode}): chmod 600 {path}")
    if info.st_uid != os.getuid():
        raise KeyFileError(f"team key file {path} belongs to another user")
    try:
        key = bytes.fromhex(path.read_text().strip())
    except OSError as exc:
        raise KeyFileError(f"team key file {path}: {exc.strerror}") from None
    except ValueError:  # not hexadecimal digits, or not text at all
        key = b""
    if len(key) != KEY_BYTES:
        raise KeyFileError(f"team key file {path} must hold {2 * KEY_BYTES} hexadecimal digits")
    return key


class TopicMac:
    """HMAC-SHA256 under ``key`` of the messages of ``topic``: ``hmac.digest(key, topic
    + NUL + content, "sha256")``, with the key's padded blocks and the topic hashed once
    (RFC 2104's inner and outer hashes, copied for each message): a tag in 1.2 us here
    against 3.2 for ``hmac.digest``, at every agent's every round."""

    def __init__(self, key: bytes, topic: str) -> None:
        block = key.ljust(64, b"\0")  # a 32-byte key is its own block, padded
        self._inner = hashlib.sha256(bytes(b ^ 0x36 for b in block) + topic.encode() + b"\0")
        self._outer = hashlib.sha256(bytes(b ^ 0x5C for b in block))

    def tag(self, content: bytes) -> bytes:
        """The tag of ``content`` (a message's bytes after its encapsulation, up to its tag)."""
        inner = self._inner.copy()
        inner.update(content)
        outer = self._outer.copy()
        outer.update(inner.digest())
        return outer.digest()


def sign(mac: TopicMac | None, message: bytes) -> bytes:
    """``message`` (serialized, ending in a zero tag) with its tag; unchanged without a key."""
    if mac is None:
        return message
    return message[:-TAG_BYTES] + mac.tag(message[4:-TAG_BYTES])


class Verifier:
    """Checks the messages of one topic's sender: each tag, and that sequence numbers
    only grow.

    A verifier starts knowing no sequence number: with a key used for more than one
    run (agents on other machines), a message recorded in an earlier run is taken if
    it comes before the sender's first of this one (docs/faults.md)."""

    def __init__(self, key: bytes, topic: str) -> None:
        self._mac = TopicMac(key, topic)
        self._last = -1

    def check(self, message: bytes) -> str:
        """Why ``message`` must be dropped ("" if it may be read)."""
        if len(message) > MAX_MESSAGE_BYTES:
            return OVERSIZED
        if len(message) < 4 + TRAILER_BYTES or message[:2] != LITTLE_ENDIAN_CDR:
            return MALFORMED
        claimed = message[-TAG_BYTES:]
        if claimed == UNSIGNED:
            return UNSIGNED_REASON
        if not hmac.compare_digest(claimed, self._mac.tag(message[4:-TAG_BYTES])):
            return FORGED
        sequence = int.from_bytes(message[-TRAILER_BYTES:-TAG_BYTES], "little")
        if sequence <= self._last:
            return REPLAYED
        self._last = sequence
        return ""


def team_key(environ: dict[str, str] | None = None) -> bytes | None:
    """The team's key, from the file :data:`KEY_FILE_VARIABLE` names; None if it names none.

    :raises KeyFileError: for a key file that cannot be used.
    """
    environ = os.environ if environ is None else environ
    path = environ.get(KEY_FILE_VARIABLE)
    return read_key_file(path) if path else None


class SequenceNumbers:
    """A sender's sequence numbers: from the wall clock's nanoseconds at its start, so
    that a sender started again goes on above its old numbers, then one more each time."""

    def __init__(self) -> None:
        self._next = time.time_ns()

    def take(self) -> int:
        """The next message's number."""
        self._next += 1
        return self._next
