"""Tenants and API keys, managed from the command line (``disasm tenants`` / ``disasm keys``).

Keys are shown once, when made; the database holds their SHA-256 only (:mod:`app.auth`).
A revoked key is refused from the next request on: the API looks every key up (an indexed
query), no process keeps a copy. Every action is written to ``audit_log`` with the actor.
"""

from __future__ import annotations

import getpass
import socket
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from app.auth import add_key, generate_key
from app.db.models import ApiKey, AuditEntry, Tenant, new_id, utcnow
from planning_core.errors import InputError


def cli_actor() -> str:
    """``cli:<user>@<host>``: who runs the command."""
    try:
        user = getpass.getuser()
    except Exception:  # no login name (containers): the uid is still telling
        user = "unknown"
    return f"cli:{user}@{socket.gethostname()}"


@dataclass(frozen=True)
class KeyInfo:
    id: str
    tenant: str
    prefix: str
    created_at: datetime
    revoked_at: datetime | None


def _tenant(s: Session, name_or_id: str) -> Tenant:
    t = s.get(Tenant, name_or_id) or s.scalars(select(Tenant).where(Tenant.name == name_or_id)).first()
    if t is None:
        raise InputError(f"no tenant named or with id {name_or_id!r}", code="unknown-tenant", field="tenant")
    return t


def create_tenant(sessions: sessionmaker[Session], name: str, actor: str) -> tuple[str, str, str]:
    """A new tenant with one key; returns (tenant id, key id, key). The key is shown once."""
    if not name.strip():
        raise InputError("a tenant needs a name", code="invalid-tenant", field="name")
    key = generate_key()
    try:
        with sessions() as s, s.begin():
            tenant = Tenant(id=new_id("ten"), name=name)
            s.add(tenant)
            s.flush()
            row = add_key(s, tenant.id, key)
            s.flush()
            s.add(
                AuditEntry(actor=actor, action="tenant.create", tenant_id=tenant.id, detail=f"name {name!r}")
            )
            s.add(
                AuditEntry(
                    actor=actor, action="key.create", tenant_id=tenant.id, key_id=row.id, detail=row.prefix
                )
            )
            return tenant.id, row.id, key
    except IntegrityError:
        raise InputError(
            f"a tenant named {name!r} exists already", code="tenant-exists", field="name"
        ) from None


def list_tenants(sessions: sessionmaker[Session]) -> list[tuple[str, str, int]]:
    """(id, name, active keys) of every tenant, by name."""
    with sessions() as s:
        out = []
        for t in s.scalars(select(Tenant).order_by(Tenant.name)):
            n = len(
                list(
                    s.scalars(select(ApiKey.id).where(ApiKey.tenant_id == t.id, ApiKey.revoked_at.is_(None)))
                )
            )
            out.append((t.id, t.name, n))
        return out


def create_key(sessions: sessionmaker[Session], tenant: str, actor: str) -> tuple[str, str]:
    """A new key for ``tenant`` (name or id); returns (key id, key). The key is shown once."""
    key = generate_key()
    with sessions() as s, s.begin():
        t = _tenant(s, tenant)
        row = add_key(s, t.id, key)
        s.flush()
        s.add(AuditEntry(actor=actor, action="key.create", tenant_id=t.id, key_id=row.id, detail=row.prefix))
        return row.id, key


def list_keys(sessions: sessionmaker[Session], tenant: str | None = None) -> list[KeyInfo]:
    """Keys (never their value) of one tenant or of all, oldest first."""
    with sessions() as s:
        q = select(ApiKey, Tenant.name).join(Tenant, Tenant.id == ApiKey.tenant_id)
        if tenant is not None:
            q = q.where(ApiKey.tenant_id == _tenant(s, tenant).id)
        rows = s.execute(q.order_by(ApiKey.created_at, ApiKey.id)).all()
        return [KeyInfo(k.id, name, k.prefix, k.created_at, k.revoked_at) for k, name in rows]


def revoke_key(sessions: sessionmaker[Session], key_id: str, actor: str) -> KeyInfo:
    """Revoke key ``key_id``: refused from the next request on. Revoking twice is an error."""
    with sessions() as s, s.begin():
        row = s.get(ApiKey, key_id)
        if row is None:
            raise InputError(f"no API key with id {key_id!r}", code="unknown-key", field="key_id")
        if row.revoked_at is not None:
            raise InputError(
                f"key {key_id!r} was revoked at {row.revoked_at:%Y-%m-%d %H:%M:%S}",
                code="revoked",
                field="key_id",
            )
        row.revoked_at = utcnow()
        s.add(
            AuditEntry(
                actor=actor, action="key.revoke", tenant_id=row.tenant_id, key_id=row.id, detail=row.prefix
            )
        )
        t = s.get(Tenant, row.tenant_id)
        return KeyInfo(row.id, t.name if t else row.tenant_id, row.prefix, row.created_at, row.revoked_at)


def audit(sessions: sessionmaker[Session], limit: int = 100) -> list[AuditEntry]:
    """The newest audit entries, newest first."""
    with sessions() as s:
        rows = list(s.scalars(select(AuditEntry).order_by(AuditEntry.id.desc()).limit(limit)))
        s.expunge_all()
        return rows
