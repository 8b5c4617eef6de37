"""``/v1/webhooks``: per-tenant webhook subscriptions, their delivery log and redelivery.

Events are signed per Standard Webhooks (see :mod:`app.webhooks.signing`); the outbox and the
senders are :mod:`app.webhooks.outbox` and :mod:`app.webhooks.sender`.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Response

from app.api.v1.common import problems
from app.auth import Ctx, TenantId
from app.schemas.webhooks import (
    DeliveryOut,
    DeliveryPage,
    DeliveryState,
    WebhookCreate,
    WebhookCreated,
    WebhookList,
    WebhookOut,
    WebhookPatch,
)
from app.services import webhooks as service

router = APIRouter(prefix="/webhooks", tags=["webhooks"])


@router.post(
    "",
    status_code=201,
    response_model=WebhookCreated,
    responses=problems(409),
    summary="Subscribe a URL to job events (the signing secret is shown once, in this answer)",
    description="Every job state change (job.queued, job.running per planning level, job.succeeded, "
    "job.failed, job.cancelled) is POSTed to the URL, signed per Standard Webhooks (webhook-id, "
    "webhook-timestamp, webhook-signature: v1,<base64 HMAC-SHA256 of id.timestamp.body>). Failed "
    "deliveries are retried per DISASM_WEBHOOK_RETRY_SCHEDULE_S (27.6 h by default). Only http(s) "
    "URLs whose host DISASM_WEBHOOK_ALLOWED_HOSTS allows are taken (422 naming the url otherwise).",
)
def create_webhook(ctx: Ctx, tenant: TenantId, response: Response, body: WebhookCreate) -> WebhookCreated:
    with ctx.sessions() as s, s.begin():
        out = service.create(s, ctx.settings, tenant, body)
    response.headers["Location"] = f"/v1/webhooks/{out.id}"
    return out


@router.get("", response_model=WebhookList, responses=problems())
def list_webhooks(ctx: Ctx, tenant: TenantId) -> WebhookList:
    with ctx.sessions() as s:
        return WebhookList(items=service.list_for(s, tenant))


@router.get("/{webhook_id}", response_model=WebhookOut, responses=problems(404))
def get_webhook(ctx: Ctx, tenant: TenantId, webhook_id: str) -> WebhookOut:
    with ctx.sessions() as s:
        return service.to_out(service.get_owned(s, tenant, webhook_id))


@router.patch(
    "/{webhook_id}", response_model=WebhookOut, responses=problems(404), summary="Enable or disable"
)
def patch_webhook(ctx: Ctx, tenant: TenantId, webhook_id: str, body: WebhookPatch) -> WebhookOut:
    with ctx.sessions() as s, s.begin():
        return service.set_enabled(s, tenant, webhook_id, body.enabled)


@router.delete("/{webhook_id}", status_code=204, responses=problems(404), response_class=Response)
def delete_webhook(ctx: Ctx, tenant: TenantId, webhook_id: str) -> Response:
    with ctx.sessions() as s, s.begin():
        service.remove(s, tenant, webhook_id)
    return Response(status_code=204)


@router.get(
    "/{webhook_id}/deliveries",
    response_model=DeliveryPage,
    responses=problems(404),
    summary="The delivery log: each event sent to this subscription with every attempt",
)
def list_deliveries(
    ctx: Ctx,
    tenant: TenantId,
    webhook_id: str,
    state: Annotated[DeliveryState | None, Query(description="only deliveries in this state")] = None,
    job_id: Annotated[str | None, Query(max_length=40, description="only this job's events")] = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> DeliveryPage:
    with ctx.sessions() as s:
        items, total = service.deliveries(s, tenant, webhook_id, state, job_id, limit, offset)
    return DeliveryPage(items=items, total=total, limit=limit, offset=offset)


@router.post(
    "/{webhook_id}/deliveries/{delivery_id}/redeliver",
    status_code=202,
    response_model=DeliveryOut,
    responses=problems(404, 409),
    summary="Send a delivery again (same webhook-id; a fresh timestamp and signature)",
)
def redeliver(ctx: Ctx, tenant: TenantId, webhook_id: str, delivery_id: str) -> DeliveryOut:
    with ctx.sessions() as s, s.begin():
        return service.redeliver(s, tenant, webhook_id, delivery_id)
