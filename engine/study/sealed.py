"""Sealed files: a study's saved agents, kept in a form that tells nothing
of the condition without the study's secret.

An agent saved in a study is a ``.npz`` like any other (io.py's format),
but its members (``theta`` only for an actor-critic), its metadata (the
kind, ``n_features``, the settings) and its size (52 KB for task-sarsa,
230 KB for the face agents) would each tell the conditions apart. So it is
written sealed: padded to one size for every condition of the study, then
encrypted and authenticated with keys drawn from the allocation's seed.

    MAGIC | nonce (16 bytes) | ciphertext (size bytes) | tag (32 bytes)

The ciphertext is the archive's length (8 bytes), the archive, then zeros
up to ``size``, XORed with a SHAKE-256 keystream of the stream key and the
nonce; the tag is HMAC-SHA-256 of everything before it under a second key.
Only the standard library: no dependency for it. ``facevalue study unseal``
gives the ``.npz`` back (and logs it).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
from pathlib import Path

import numpy as np

MAGIC = b"facevalue-sealed/1\n"
NONCE = 16
TAG = 32
_LENGTH = 8
#: A sealed archive's size is a multiple of this (and at least a fresh agent's and this much more).
UNIT = 1 << 16


def keys(secret: bytes) -> tuple[bytes, bytes]:
    """The stream key and the tag key, from the allocation's secret."""
    return (hashlib.sha256(b"facevalue-sealed/1 stream" + secret).digest(),
            hashlib.sha256(b"facevalue-sealed/1 tag" + secret).digest())


def padded_size(largest: int) -> int:
    """The sealed size for archives of up to about ``largest`` bytes: room
    for what an agent's face state adds while it learns (the expression
    basis' vectors, some kilobytes), rounded up to ``UNIT``."""
    return -(-(largest + _LENGTH + UNIT) // UNIT) * UNIT


def _stream(key: bytes, nonce: bytes, n: int) -> np.ndarray:
    return np.frombuffer(hashlib.shake_256(key + nonce).digest(n), dtype=np.uint8)


def seal(plain: bytes, secret: bytes, size: int) -> bytes:
    """``plain`` sealed to ``size`` bytes of ciphertext (a multiple of
    ``size`` if it does not fit: an archive larger than any seen)."""
    stream_key, tag_key = keys(secret)
    need = _LENGTH + len(plain)
    total = size * max(1, -(-need // size))
    body = np.zeros(total, dtype=np.uint8)
    body[:need] = np.frombuffer(len(plain).to_bytes(_LENGTH, "big") + plain, dtype=np.uint8)
    nonce = secrets.token_bytes(NONCE)
    cipher = (body ^ _stream(stream_key, nonce, total)).tobytes()
    head = MAGIC + nonce + cipher
    return head + hmac.new(tag_key, head, hashlib.sha256).digest()


def is_sealed(path: Path | str) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def unseal(blob: bytes, secret: bytes, source: str = "the file") -> bytes:
    """The archive sealed in ``blob``; a ``ValueError`` naming ``source`` if
    it is not sealed, damaged, or sealed by another study."""
    stream_key, tag_key = keys(secret)
    if not blob.startswith(MAGIC) or len(blob) < len(MAGIC) + NONCE + _LENGTH + TAG:
        raise ValueError(f"{source}: not a sealed facevalue file (expected one a study saved)")
    head, tag = blob[:-TAG], blob[-TAG:]
    if not hmac.compare_digest(hmac.new(tag_key, head, hashlib.sha256).digest(), tag):
        raise ValueError(f"{source}: its seal does not match this study's key (damaged, or from another study)")
    nonce, cipher = head[len(MAGIC): len(MAGIC) + NONCE], head[len(MAGIC) + NONCE:]
    body = (np.frombuffer(cipher, dtype=np.uint8) ^ _stream(stream_key, nonce, len(cipher))).tobytes()
    n = int.from_bytes(body[:_LENGTH], "big")
    if n > len(body) - _LENGTH:
        raise ValueError(f"{source}: damaged (its length field is past its end)")
    return body[_LENGTH: _LENGTH + n]


def write_private(path: Path | str, data: bytes) -> Path:
    """``data`` in ``path``, owner-only (0600 whatever the umask), replaced whole."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{secrets.token_hex(4)}")
    fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        os.fchmod(fd, 0o600)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path
