"""Standard Webhooks signatures (https://www.standardwebhooks.com, spec v1).

A message is signed with HMAC-SHA256 over ``{webhook-id}.{webhook-timestamp}.{body}`` with the
subscription's secret, sent as ``webhook-signature: v1,<base64 digest>``. The secret is
``whsec_`` followed by the base64 of the key bytes (24 random bytes here, the spec asks for
between 24 and 64). ``verify`` is what a receiver runs; the tests and the client use it too.
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import secrets
import time

__all__ = ["PREFIX", "SignatureError", "new_secret", "sign", "verify"]

PREFIX = "whsec_"
TOLERANCE_S = 300
"""Receivers refuse timestamps further than this from their clock (replay protection)."""


class SignatureError(ValueError):
    """The message's signature does not verify (or its timestamp is out of tolerance)."""


def new_secret() -> str:
    return PREFIX + base64.b64encode(secrets.token_bytes(24)).decode()


def _key(secret: str) -> bytes:
    if not secret.startswith(PREFIX):
        raise ValueError("a webhook secret starts with whsec_")
    return base64.b64decode(secret[len(PREFIX) :], validate=True)


def sign(secret: str, msg_id: str, timestamp: int, body: bytes) -> str:
    """The ``webhook-signature`` header value for one message."""
    signed = f"{msg_id}.{timestamp}.".encode() + body
    digest = hmac.new(_key(secret), signed, hashlib.sha256).digest()
    return "v1," + base64.b64encode(digest).decode()


def verify(
    secret: str,
    headers: dict[str, str],
    body: bytes,
    now: float | None = None,
    tolerance_s: float = TOLERANCE_S,
) -> str:
    """Check a received message (header names lower-case); returns its ``webhook-id``."""
    try:
        msg_id, ts_text, sig_header = (
            headers["webhook-id"],
            headers["webhook-timestamp"],
            headers["webhook-signature"],
        )
    except KeyError as err:
        raise SignatureError(f"missing header {err.args[0]}") from None
    try:
        ts = int(ts_text)
    except ValueError:
        raise SignatureError("webhook-timestamp is not an integer") from None
    if abs((time.time() if now is None else now) - ts) > tolerance_s:
        raise SignatureError("webhook-timestamp is outside the tolerance")
    expected = sign(secret, msg_id, ts, body).split(",", 1)[1]
    # the header may carry several space-separated signatures (key rotation): any may match
    for candidate in sig_header.split(" "):
        version, _, value = candidate.partition(",")
        if version == "v1" and hmac.compare_digest(value, expected):
            return msg_id
    raise SignatureError("no signature matches")
