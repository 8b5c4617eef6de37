"""Receiving the service's webhooks: verify a message (Standard Webhooks, v1 signatures).

The same check the service's tests run on every message (the implementation is the service's
own, :mod:`app.webhooks.signing`, which needs nothing but the standard library)."""

from __future__ import annotations

from collections.abc import Mapping

from app.webhooks.signing import SignatureError, verify

__all__ = ["SignatureError", "verify_webhook"]


def verify_webhook(secret: str, headers: Mapping[str, str], body: bytes) -> str:
    """Verify one received message (any header-name case); returns its ``webhook-id``, the
    key to drop duplicates by (a retried or redelivered message keeps its id)."""
    return verify(secret, {k.lower(): v for k, v in headers.items()}, body)
