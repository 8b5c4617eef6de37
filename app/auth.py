"""API-key authentication: ``X-API-Key`` -> tenant. Keys are stored as SHA-256 digests.

Keys are 256-bit random tokens (``dsm_...``), so a fast unsalted hash is safe and lets a key
be looked up by its digest. ``DISASM_AUTH_DISABLED=true`` maps every request to the
``default`` tenant (development only; logged loudly at startup).
"""

from __future__ import annotations

import hashlib
import logging
import secrets
from typing import Annotated

from fastapi import Depends, Security
from fastapi.security import APIKeyHeader
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from app.context import DEFAULT_TENANT, ServiceContext, get_context
from app.db.models import ApiKey, AuditEntry, Tenant, new_id
from app.problems import ProblemError, ProblemItem
from app.settings import Settings

log = logging.getLogger(__name__)

api_key_header = APIKeyHeader(name="X-API-Key", auto_error=False, description="API key of your tenant")


def hash_key(key: str) -> str:
    return hashlib.sha256(key.encode("utf-8")).hexdigest()


def generate_key() -> str:
    return "dsm_" + secrets.token_urlsafe(32)


def add_key(session: Session, tenant_id: str, key: str) -> ApiKey:
    row = ApiKey(id=new_id("key"), tenant_id=tenant_id, key_hash=hash_key(key), prefix=key[:10])
    session.add(row)
    return row


def create_tenant(sessions: sessionmaker[Session], name: str, key: str | None = None) -> tuple[str, str]:
    """Create tenant ``name`` with one API key (generated unless given); returns (tenant_id, key)."""
    key = key or generate_key()
    with sessions() as s, s.begin():
        tenant = Tenant(id=new_id("ten"), name=name)
        s.add(tenant)
        s.flush()
        add_key(s, tenant.id, key)
    return tenant.id, key


def _default_tenant(s: Session) -> Tenant | None:
    return s.scalars(select(Tenant).where(Tenant.name == DEFAULT_TENANT)).first()


def ensure_first_tenant(sessions: sessionmaker[Session], settings: Settings) -> str | None:
    """Make sure the ``default`` tenant exists and ``DISASM_API_KEY`` (if set) is one of its keys.

    Returns a newly generated key when one had to be made (the caller logs it once), else None.
    Safe when several API processes start at once (unique constraints decide the race).
    """
    generated: str | None = None
    try:
        with sessions() as s, s.begin():
            tenant = _default_tenant(s)
            if tenant is None:
                tenant = Tenant(id=new_id("ten"), name=DEFAULT_TENANT)
                s.add(tenant)
                s.flush()
                s.add(
                    AuditEntry(actor="startup", action="tenant.create", tenant_id=tenant.id, detail="default")
                )
                if settings.api_key is None:
                    generated = generate_key()
                    row = add_key(s, tenant.id, generated)
                    s.flush()
                    s.add(
                        AuditEntry(
                            actor="startup",
                            action="key.create",
                            tenant_id=tenant.id,
                            key_id=row.id,
                            detail=row.prefix,
                        )
                    )
            if settings.api_key is not None:
                exists = s.scalars(
                    select(ApiKey).where(ApiKey.key_hash == hash_key(settings.api_key))
                ).first()
                if exists is None:
                    add_key(s, tenant.id, settings.api_key)
    except IntegrityError:
        log.info("first tenant was created concurrently by another process")
        return None
    return generated


def unauthorized(detail: str) -> ProblemError:
    return ProblemError(
        401,
        "unauthorized",
        detail,
        [ProblemItem(field="X-API-Key", code="unauthorized", message=detail)],
        headers={"WWW-Authenticate": "ApiKey"},
    )


INVALID_KEY = "The API key is not valid."


def not_initialised() -> ProblemError:
    return ProblemError(503, "not-initialised", "The default tenant does not exist yet.")


def key_digest(settings: Settings, api_key: str | None) -> str | None:
    """SHA-256 of the request's key (None when authentication is disabled); 401 when it is missing."""
    if settings.auth_disabled:
        return None
    if not api_key:
        raise unauthorized("An X-API-Key header is required.")
    return hash_key(api_key)


def current_tenant(
    ctx: Annotated[ServiceContext, Depends(get_context)],
    api_key: Annotated[str | None, Security(api_key_header)] = None,
) -> str:
    """Tenant id of the request; 401 problem when the key is missing or unknown."""
    digest = key_digest(ctx.settings, api_key)
    # no cache: one indexed lookup per request, so a revoked key is refused at once
    with ctx.sessions() as s:
        if ctx.settings.auth_disabled:
            tenant = _default_tenant(s)
            if tenant is None:
                raise not_initialised()
            return tenant.id
        row = s.scalars(select(ApiKey).where(ApiKey.key_hash == digest, ApiKey.revoked_at.is_(None))).first()
        if row is None:
            raise unauthorized(INVALID_KEY)
        return row.tenant_id


TenantId = Annotated[str, Depends(current_tenant)]
ApiKeyHeader = Annotated[str | None, Security(api_key_header)]  # for handlers that check the key themselves
Ctx = Annotated[ServiceContext, Depends(get_context)]
