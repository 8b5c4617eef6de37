"""The webhook senders: deliver the outbox, retry with back-off, log every attempt.

One :class:`WebhookSender` thread runs in every worker's main process and in the
``disasm serve`` process. Each pass (every ``webhook_send_interval_s``) it takes the due
deliveries of enabled subscriptions: it sets their ``lease_until`` in one transaction
(``FOR UPDATE SKIP LOCKED`` on PostgreSQL, so two senders never take the same row), posts
them (each subscription's in creation order, several subscriptions at once), then records
each attempt. A sender killed between the post and the record leaves the lease to expire
(``webhook_lease_s``) and another sender posts the message again with the same
``webhook-id``: delivery is at least once, and receivers drop duplicates by that id.

A 2xx answer delivers. Anything else (another status, a timeout, a refused connection) is a
failed attempt: the next one is due after the next delay of ``webhook_retry_schedule_s``;
when the schedule is used up the delivery is ``failed``, and after ``webhook_disable_after``
failed deliveries in a row the subscription is disabled with the reason. Redirects are not
followed (the allowed hosts are checked on the URL that is called).
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from datetime import timedelta

import httpx
from sqlalchemy import or_, select, update
from sqlalchemy.orm import Session, sessionmaker

from app.db.models import WebhookAttempt, WebhookDelivery, WebhookSubscription, utcnow
from app.settings import Settings
from app.webhooks.hosts import HostPolicy, UrlRefused
from app.webhooks.signing import sign

__all__ = ["BATCH", "WebhookSender", "send_due"]

log = logging.getLogger(__name__)
BATCH = 200
"""Deliveries one pass takes at most."""
USER_AGENT = "disasm-webhooks/1"


@dataclass(frozen=True)
class _Taken:
    id: str
    subscription_id: str
    url: str
    secret: str
    payload: str


@dataclass(frozen=True)
class _Outcome:
    status_code: int | None
    error: str | None
    duration_ms: float

    @property
    def ok(self) -> bool:
        return self.status_code is not None and 200 <= self.status_code < 300


def _take(sessions: sessionmaker[Session], settings: Settings) -> list[_Taken]:
    now = utcnow()
    with sessions() as s, s.begin():
        rows = s.execute(
            select(
                WebhookDelivery.id,
                WebhookDelivery.subscription_id,
                WebhookSubscription.url,
                WebhookSubscription.secret,
                WebhookDelivery.payload,
            )
            .join(WebhookSubscription, WebhookSubscription.id == WebhookDelivery.subscription_id)
            .where(
                WebhookDelivery.state == "pending",
                WebhookDelivery.next_attempt_at <= now,
                or_(WebhookDelivery.lease_until.is_(None), WebhookDelivery.lease_until < now),
                WebhookSubscription.enabled.is_(True),
            )
            .order_by(WebhookDelivery.created_at, WebhookDelivery.id)
            .limit(BATCH)
            .with_for_update(skip_locked=True, of=WebhookDelivery)
        ).all()
        if not rows:
            return []
        lease = now + timedelta(seconds=settings.webhook_lease_s)
        taken = []
        for r in rows:
            # compare-and-set per row: SQLite has no SKIP LOCKED, and under `disasm serve` the
            # server and its worker both send; only the sender whose UPDATE matched posts it
            n = s.execute(
                update(WebhookDelivery)
                .where(
                    WebhookDelivery.id == r.id,
                    WebhookDelivery.state == "pending",
                    or_(WebhookDelivery.lease_until.is_(None), WebhookDelivery.lease_until < now),
                )
                .values(lease_until=lease)
                .execution_options(synchronize_session=False)
            ).rowcount  # type: ignore[attr-defined]
            if n:
                taken.append(_Taken(r.id, r.subscription_id, r.url, r.secret, r.payload))
    return taken


def _post(client: httpx.Client, policy: HostPolicy, item: _Taken) -> _Outcome:
    body = item.payload.encode()
    t0 = time.perf_counter()
    try:
        policy.check(item.url)  # the setting may have changed since the subscription was made
        ts = int(time.time())
        headers = {
            "content-type": "application/json",
            "user-agent": USER_AGENT,
            "webhook-id": item.id,
            "webhook-timestamp": str(ts),
            "webhook-signature": sign(item.secret, item.id, ts, body),
        }
        r = client.post(item.url, content=body, headers=headers)
        return _Outcome(r.status_code, None if r.is_success else f"HTTP {r.status_code}", _ms(t0))
    except UrlRefused as err:
        return _Outcome(None, f"refused: {err}"[:500], _ms(t0))
    except httpx.HTTPError as err:
        return _Outcome(None, f"{type(err).__name__}: {err}"[:500], _ms(t0))


def _ms(t0: float) -> float:
    return round((time.perf_counter() - t0) * 1000, 3)


def _record(sessions: sessionmaker[Session], settings: Settings, item: _Taken, out: _Outcome) -> str:
    """Store one attempt's outcome; returns the delivery's new state."""
    now = utcnow()
    delays = settings.webhook_retry_delays
    sender = f"{socket.gethostname()}:{os.getpid()}"
    with sessions() as s, s.begin():
        d = s.get(WebhookDelivery, item.id)
        sub = s.get(WebhookSubscription, item.subscription_id)
        if d is None or sub is None:  # the subscription was deleted meanwhile
            return "gone"
        s.add(
            WebhookAttempt(
                delivery_id=d.id,
                at=now,
                status_code=out.status_code,
                error=out.error,
                duration_ms=out.duration_ms,
                sender=sender,
            )
        )
        d.attempts += 1
        d.last_status, d.last_error, d.lease_until = out.status_code, out.error, None
        if out.ok:
            d.state, d.delivered_at = "delivered", now
            sub.consecutive_failures = 0
        elif d.attempts <= len(delays):
            d.next_attempt_at = now + timedelta(seconds=delays[d.attempts - 1])
        else:
            d.state = "failed"
            sub.consecutive_failures += 1
            if sub.enabled and sub.consecutive_failures >= settings.webhook_disable_after:
                sub.enabled, sub.disabled_at = False, now
                sub.disabled_reason = (
                    f"disabled after {sub.consecutive_failures} deliveries in a row failed every "
                    f"attempt; last: {out.error}"
                )[:500]
                log.warning("webhook subscription %s disabled: %s", sub.id, sub.disabled_reason)
        return d.state


def send_due(sessions: sessionmaker[Session], settings: Settings, client: httpx.Client) -> dict[str, int]:
    """One pass: post every due delivery once; returns counts by the deliveries' new state."""
    taken = _take(sessions, settings)
    counts: dict[str, int] = defaultdict(int)
    if not taken:
        return counts
    policy = HostPolicy.parse(settings.webhook_allowed_hosts)
    by_sub: dict[str, list[_Taken]] = defaultdict(list)
    for item in taken:
        by_sub[item.subscription_id].append(item)

    def run(items: list[_Taken]) -> list[str]:
        states = []
        for i, item in enumerate(items):
            state = _record(sessions, settings, item, _post(client, policy, item))
            states.append(state)
            if state != "delivered":
                # the endpoint is failing: its other deliveries go back (lease cleared) for the
                # next pass, so a dead endpoint costs one attempt per pass, not one per message
                release = [x.id for x in items[i + 1 :]]
                if release:
                    with sessions() as s, s.begin():
                        s.execute(
                            update(WebhookDelivery)
                            .where(WebhookDelivery.id.in_(release))
                            .values(lease_until=None)
                            .execution_options(synchronize_session=False)
                        )
                break
        return states

    groups = list(by_sub.values())
    if len(groups) == 1 or settings.webhook_sender_threads == 1:
        results = [run(g) for g in groups]
    else:
        with ThreadPoolExecutor(min(settings.webhook_sender_threads, len(groups))) as pool:
            results = list(pool.map(run, groups))
    for states in results:
        for state in states:
            counts[state] += 1
    return counts


class WebhookSender:
    """Background thread calling :func:`send_due` every ``webhook_send_interval_s``."""

    def __init__(self, sessions: sessionmaker[Session], settings: Settings) -> None:
        self.sessions = sessions
        self.settings = settings
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="disasm-webhooks", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=self.settings.webhook_timeout_s + 5)

    def _loop(self) -> None:
        timeout = httpx.Timeout(self.settings.webhook_timeout_s)
        with httpx.Client(timeout=timeout, follow_redirects=False, trust_env=False) as client:
            while not self._stop.is_set():
                try:
                    counts = send_due(self.sessions, self.settings, client)
                    if counts:
                        log.debug("webhooks: %s", dict(counts))
                        continue  # more may be due: no wait while there is work
                except Exception:
                    log.warning("webhook sender pass failed; retrying", exc_info=True)
                self._stop.wait(self.settings.webhook_send_interval_s)
