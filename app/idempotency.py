"""``Idempotency-Key`` on POSTs: same key + same body -> the same resource; other body -> 422.

Keys are per tenant and endpoint. The record is written in the same transaction as the
resource it created, so a replay can never point at something that was rolled back; a
concurrent duplicate loses on the unique constraint and is answered as a replay.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from app.db.models import IdempotencyRecord
from app.problems import ProblemError, ProblemItem

MAX_KEY = 200


def body_hash(payload: Any) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def check_key(key: str | None) -> str | None:
    if key is None:
        return None
    if not key or len(key) > MAX_KEY:
        raise ProblemError(
            422,
            "invalid-idempotency-key",
            f"Idempotency-Key must be 1..{MAX_KEY} characters.",
            [ProblemItem(field="Idempotency-Key", code="invalid", message="bad length")],
        )
    return key


def lookup(s: Session, tenant_id: str, endpoint: str, key: str, digest: str) -> IdempotencyRecord | None:
    """The earlier record for ``key`` (None: first use). 422 when it was used with another body."""
    rec = s.scalars(
        select(IdempotencyRecord).where(
            IdempotencyRecord.tenant_id == tenant_id,
            IdempotencyRecord.endpoint == endpoint,
            IdempotencyRecord.key == key,
        )
    ).first()
    if rec is not None and rec.body_sha256 != digest:
        raise ProblemError(
            422,
            "idempotency-key-reused",
            "This Idempotency-Key was already used with a different request body.",
            [ProblemItem(field="Idempotency-Key", code="idempotency-key-reused", message="other body")],
        )
    return rec


def remember(
    s: Session, tenant_id: str, endpoint: str, key: str, digest: str, status_code: int, resource_id: str
) -> None:
    s.add(
        IdempotencyRecord(
            tenant_id=tenant_id,
            endpoint=endpoint,
            key=key,
            body_sha256=digest,
            status_code=status_code,
            resource_id=resource_id,
        )
    )


def insert_once(
    sessions: sessionmaker[Session],
    row: Any,
    tenant_id: str,
    endpoint: str,
    key: str | None,
    digest: str,
    status_code: int,
) -> IdempotencyRecord | None:
    """Insert ``row`` and, with a key, its record in one transaction.

    Returns None when stored; when a concurrent request with the same key won the race
    (unique constraint), returns the winner's record so the caller answers as its replay.
    """
    try:
        with sessions() as s, s.begin():
            s.add(row)
            if key is not None:
                remember(s, tenant_id, endpoint, key, digest, status_code, row.id)
    except IntegrityError:
        with sessions() as s:
            rec = lookup(s, tenant_id, endpoint, key or "", digest)
        if rec is None:
            raise
        return rec
    return None
