"""Webhook subscriptions and their deliveries: the logic behind ``/v1/webhooks``."""

from __future__ import annotations

import orjson
from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session

from app.db.models import WebhookAttempt, WebhookDelivery, WebhookSubscription, new_id, utcnow
from app.problems import ProblemError, ProblemItem, not_found
from app.schemas.webhooks import AttemptOut, DeliveryOut, WebhookCreate, WebhookCreated, WebhookOut
from app.settings import Settings
from app.webhooks.hosts import HostPolicy, UrlRefused
from app.webhooks.signing import new_secret


def to_out(row: WebhookSubscription) -> WebhookOut:
    return WebhookOut(
        id=row.id,
        url=row.url,
        events=list(row.events),
        description=row.description,
        enabled=row.enabled,
        disabled_reason=row.disabled_reason,
        disabled_at=row.disabled_at,
        consecutive_failures=row.consecutive_failures,
        created_at=row.created_at,
    )


def list_for(s: Session, tenant_id: str) -> list[WebhookOut]:
    rows = s.scalars(
        select(WebhookSubscription)
        .where(WebhookSubscription.tenant_id == tenant_id)
        .order_by(WebhookSubscription.created_at, WebhookSubscription.id)
    )
    return [to_out(r) for r in rows]


def get_owned(s: Session, tenant_id: str, webhook_id: str) -> WebhookSubscription:
    row = s.get(WebhookSubscription, webhook_id)
    if row is None or row.tenant_id != tenant_id:
        raise not_found("webhook", webhook_id)
    return row


def create(s: Session, settings: Settings, tenant_id: str, body: WebhookCreate) -> WebhookCreated:
    try:
        HostPolicy.parse(settings.webhook_allowed_hosts).check(body.url)
    except UrlRefused as err:
        raise ProblemError(
            422,
            "url-refused",
            f"Webhook URL refused: {err}.",
            [ProblemItem(field="url", code="url-refused", message=str(err))],
        ) from None
    n = s.scalar(
        select(func.count())
        .select_from(WebhookSubscription)
        .where(WebhookSubscription.tenant_id == tenant_id)
    )
    if int(n or 0) >= settings.webhook_max_subscriptions:
        raise ProblemError(
            409,
            "too-many-webhooks",
            f"A tenant may have {settings.webhook_max_subscriptions} webhook subscriptions; "
            "delete one first.",
        )
    row = WebhookSubscription(
        id=new_id("wh"),
        tenant_id=tenant_id,
        url=body.url,
        events=sorted(set(body.events)),
        description=body.description,
        secret=new_secret(),
        enabled=True,
        consecutive_failures=0,
        created_at=utcnow(),
    )
    s.add(row)
    s.flush()
    return WebhookCreated(**to_out(row).model_dump(), secret=row.secret)


def set_enabled(s: Session, tenant_id: str, webhook_id: str, enabled: bool) -> WebhookOut:
    row = get_owned(s, tenant_id, webhook_id)
    row.enabled = enabled
    if enabled:
        row.disabled_reason, row.disabled_at, row.consecutive_failures = None, None, 0
    else:
        row.disabled_reason, row.disabled_at = "disabled by the tenant", utcnow()
    s.flush()
    return to_out(row)


def remove(s: Session, tenant_id: str, webhook_id: str) -> None:
    row = get_owned(s, tenant_id, webhook_id)
    ids = select(WebhookDelivery.id).where(WebhookDelivery.subscription_id == row.id)
    s.execute(delete(WebhookAttempt).where(WebhookAttempt.delivery_id.in_(ids)))
    s.execute(delete(WebhookDelivery).where(WebhookDelivery.subscription_id == row.id))
    s.delete(row)


def delivery_out(s: Session, d: WebhookDelivery) -> DeliveryOut:
    attempts = s.scalars(
        select(WebhookAttempt).where(WebhookAttempt.delivery_id == d.id).order_by(WebhookAttempt.id)
    )
    return DeliveryOut(
        id=d.id,
        event_type=d.event_type,
        job_id=d.job_id,
        state=d.state,  # type: ignore[arg-type]
        attempts=d.attempts,
        created_at=d.created_at,
        next_attempt_at=d.next_attempt_at if d.state == "pending" else None,
        delivered_at=d.delivered_at,
        last_status=d.last_status,
        last_error=d.last_error,
        payload=orjson.loads(d.payload),
        log=[AttemptOut.model_validate(a, from_attributes=True) for a in attempts],
    )


def deliveries(
    s: Session,
    tenant_id: str,
    webhook_id: str,
    state: str | None,
    job_id: str | None,
    limit: int,
    offset: int,
) -> tuple[list[DeliveryOut], int]:
    """The subscription's deliveries, newest first, each with its attempts."""
    get_owned(s, tenant_id, webhook_id)
    where = [WebhookDelivery.subscription_id == webhook_id]
    if state is not None:
        where.append(WebhookDelivery.state == state)
    if job_id is not None:
        where.append(WebhookDelivery.job_id == job_id)
    total = s.scalar(select(func.count()).select_from(WebhookDelivery).where(*where))
    rows = s.scalars(
        select(WebhookDelivery)
        .where(*where)
        .order_by(WebhookDelivery.created_at.desc(), WebhookDelivery.id.desc())
        .limit(limit)
        .offset(offset)
    )
    return [delivery_out(s, d) for d in rows], int(total or 0)


def redeliver(s: Session, tenant_id: str, webhook_id: str, delivery_id: str) -> DeliveryOut:
    """Send a delivery again as soon as a sender passes (same webhook-id, a fresh timestamp)."""
    sub = get_owned(s, tenant_id, webhook_id)
    d = s.get(WebhookDelivery, delivery_id)
    if d is None or d.subscription_id != sub.id:
        raise not_found("delivery", delivery_id, field="delivery_id")
    if not sub.enabled:
        raise ProblemError(
            409,
            "webhook-disabled",
            f"Webhook {sub.id} is disabled ({sub.disabled_reason}); enable it (PATCH) to redeliver.",
            [ProblemItem(field="webhook_id", code="webhook-disabled", message=sub.disabled_reason or "")],
        )
    d.state, d.next_attempt_at, d.lease_until = "pending", utcnow(), None
    s.flush()
    return delivery_out(s, d)
