"""``DisasmClient``: upload, submit, wait, download, webhooks (httpx, synchronous)."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx

from disasm_client.models import Assembly, Delivery, Job, JobPage, Webhook, WebhookCreated

__all__ = ["ROUTES", "ApiError", "DisasmClient"]

ROUTES: tuple[tuple[str, str], ...] = (
    ("post", "/v1/assemblies"),
    ("get", "/v1/assemblies"),
    ("get", "/v1/assemblies/{assembly_id}"),
    ("post", "/v1/jobs"),
    ("get", "/v1/jobs"),
    ("get", "/v1/jobs/{job_id}"),
    ("delete", "/v1/jobs/{job_id}"),
    ("get", "/v1/jobs/{job_id}/plan"),
    ("get", "/v1/jobs/{job_id}/schedule"),
    ("get", "/v1/jobs/{job_id}/schedule.xml"),
    ("get", "/v1/jobs/{job_id}/schedule.csv"),
    ("get", "/v1/jobs/{job_id}/gantt.svg"),
    ("post", "/v1/webhooks"),
    ("get", "/v1/webhooks"),
    ("delete", "/v1/webhooks/{webhook_id}"),
    ("patch", "/v1/webhooks/{webhook_id}"),
    ("get", "/v1/webhooks/{webhook_id}/deliveries"),
    ("post", "/v1/webhooks/{webhook_id}/deliveries/{delivery_id}/redeliver"),
)
"""Every (method, path) this client calls: the drift test finds each in the OpenAPI document."""


class ApiError(Exception):
    """A problem+json answer (RFC 9457): ``status``, ``code`` (its ``type`` tail), ``detail``
    and ``errors`` (each naming the field, part or file)."""

    def __init__(self, status: int, body: dict[str, Any], retry_after: float | None = None) -> None:
        self.status = status
        self.body = body
        self.detail = str(body.get("detail") or body.get("title") or f"HTTP {status}")
        self.errors: list[dict[str, Any]] = list(body.get("errors") or [])
        self.code = self.errors[0].get("code") if self.errors else None
        self.retry_after = retry_after
        super().__init__(f"HTTP {status}: {self.detail}")


def _retry_after(r: httpx.Response) -> float | None:
    value = r.headers.get("retry-after")
    if value is None:
        return None
    try:
        return max(0.0, float(value))
    except ValueError:
        return None


class DisasmClient:
    """A client of one disasm service. ``api_key`` goes into ``X-API-Key`` on every call."""

    def __init__(
        self,
        base_url: str,
        api_key: str | None = None,
        timeout: float = 60.0,
        transport: httpx.BaseTransport | None = None,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        headers = {"X-API-Key": api_key} if api_key else {}
        self._http = httpx.Client(base_url=base_url, headers=headers, timeout=timeout, transport=transport)
        self._sleep = sleep

    def __enter__(self) -> DisasmClient:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    # ------------------------------------------------------------------ plumbing
    def _call(self, method: str, path: str, **kw: Any) -> httpx.Response:
        r = self._http.request(method, path, **kw)
        if r.status_code >= 400:
            try:
                body = r.json()
            except ValueError:
                body = {"detail": r.text[:500]}
            raise ApiError(r.status_code, body if isinstance(body, dict) else {}, _retry_after(r))
        return r

    # ------------------------------------------------------------------ assemblies
    def upload_assembly(
        self,
        file: str | Path | bytes,
        manifest: dict[str, Any] | None = None,
        *,
        file_name: str | None = None,
        name: str | None = None,
        external_id: str | None = None,
        idempotency_key: str | None = None,
    ) -> Assembly:
        """Upload a CAD file (STEP/GLB/OBJ) or a ZIP of per-part files."""
        if isinstance(file, bytes):
            data, fname = file, file_name or "assembly.zip"
        else:
            data, fname = Path(file).read_bytes(), file_name or Path(file).name
        form: dict[str, str] = {}
        if manifest is not None:
            form["manifest"] = json.dumps(manifest)
        if name is not None:
            form["name"] = name
        if external_id is not None:
            form["external_id"] = external_id
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else {}
        r = self._call("POST", "/v1/assemblies", files={"file": (fname, data)}, data=form, headers=headers)
        return Assembly.model_validate(r.json())

    def get_assembly(self, assembly_id: str) -> Assembly:
        return Assembly.model_validate(self._call("GET", f"/v1/assemblies/{assembly_id}").json())

    def find_assembly(self, external_id: str) -> Assembly | None:
        """The tenant's assembly with this ``external_id`` (None: none has it)."""
        page = self._call("GET", "/v1/assemblies", params={"external_id": external_id, "limit": 1}).json()
        return Assembly.model_validate(page["items"][0]) if page["items"] else None

    # ------------------------------------------------------------------ jobs
    def submit_job(
        self,
        assembly_id: str,
        *,
        cell_id: str = "default",
        options: dict[str, Any] | None = None,
        external_id: str | None = None,
        priority: int = 0,
        planned_start: datetime | str | None = None,
        idempotency_key: str | None = None,
    ) -> Job:
        """Queue a planning job (409 :class:`ApiError` when the work order has an open job)."""
        body: dict[str, Any] = {"assembly_id": assembly_id, "cell_id": cell_id, "priority": priority}
        if options is not None:
            body["options"] = options
        if external_id is not None:
            body["external_id"] = external_id
        if planned_start is not None:
            body["planned_start"] = (
                planned_start.isoformat() if isinstance(planned_start, datetime) else planned_start
            )
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else {}
        return Job.model_validate(self._call("POST", "/v1/jobs", json=body, headers=headers).json())

    def get_job(self, job_id: str) -> Job:
        return Job.model_validate(self._call("GET", f"/v1/jobs/{job_id}").json())

    def list_jobs(
        self, *, status: str | None = None, external_id: str | None = None, limit: int = 50, offset: int = 0
    ) -> JobPage:
        params: dict[str, Any] = {"limit": limit, "offset": offset}
        if status is not None:
            params["status"] = status
        if external_id is not None:
            params["external_id"] = external_id
        return JobPage.model_validate(self._call("GET", "/v1/jobs", params=params).json())

    def cancel_job(self, job_id: str) -> Job:
        return Job.model_validate(self._call("DELETE", f"/v1/jobs/{job_id}").json())

    def wait(
        self,
        job_id: str,
        *,
        timeout: float = 3600.0,
        initial_interval: float = 0.5,
        max_interval: float = 15.0,
    ) -> Job:
        """Poll until the job ended: the interval doubles from ``initial_interval`` up to
        ``max_interval``; a 429 / 503 answer waits its ``Retry-After``. TimeoutError after
        ``timeout`` seconds. (With a webhook subscription, wait for ``job.succeeded`` instead.)"""
        deadline = time.monotonic() + timeout
        interval = initial_interval
        while True:
            try:
                job = self.get_job(job_id)
                if job.done:
                    return job
                pause = interval
                interval = min(max_interval, interval * 2)
            except ApiError as err:
                if err.status not in (429, 503):
                    raise
                pause = err.retry_after if err.retry_after is not None else interval
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f"job {job_id} did not end within {timeout} s")
            self._sleep(min(pause, remaining))

    # ------------------------------------------------------------------ documents
    def plan(self, job_id: str) -> dict[str, Any]:
        return dict(self._call("GET", f"/v1/jobs/{job_id}/plan").json())

    def schedule(self, job_id: str) -> dict[str, Any]:
        return dict(self._call("GET", f"/v1/jobs/{job_id}/schedule").json())

    def schedule_xml(self, job_id: str) -> bytes:
        """The B2MML ``OperationsSchedule`` (UTF-8 XML)."""
        return self._call("GET", f"/v1/jobs/{job_id}/schedule.xml").content

    def schedule_csv(self, job_id: str) -> str:
        return self._call("GET", f"/v1/jobs/{job_id}/schedule.csv").text

    def gantt_svg(self, job_id: str) -> str:
        return self._call("GET", f"/v1/jobs/{job_id}/gantt.svg").text

    # ------------------------------------------------------------------ webhooks
    def create_webhook(
        self, url: str, events: list[str] | None = None, description: str = ""
    ) -> WebhookCreated:
        """Subscribe ``url``; the answer's ``secret`` is shown only here."""
        body: dict[str, Any] = {"url": url, "description": description}
        if events is not None:
            body["events"] = events
        return WebhookCreated.model_validate(self._call("POST", "/v1/webhooks", json=body).json())

    def list_webhooks(self) -> list[Webhook]:
        items = self._call("GET", "/v1/webhooks").json()["items"]
        return [Webhook.model_validate(w) for w in items]

    def set_webhook_enabled(self, webhook_id: str, enabled: bool) -> Webhook:
        r = self._call("PATCH", f"/v1/webhooks/{webhook_id}", json={"enabled": enabled})
        return Webhook.model_validate(r.json())

    def delete_webhook(self, webhook_id: str) -> None:
        self._call("DELETE", f"/v1/webhooks/{webhook_id}")

    def deliveries(
        self, webhook_id: str, *, state: str | None = None, job_id: str | None = None, limit: int = 50
    ) -> list[Delivery]:
        params: dict[str, Any] = {"limit": limit}
        if state is not None:
            params["state"] = state
        if job_id is not None:
            params["job_id"] = job_id
        items = self._call("GET", f"/v1/webhooks/{webhook_id}/deliveries", params=params).json()["items"]
        return [Delivery.model_validate(d) for d in items]

    def redeliver(self, webhook_id: str, delivery_id: str) -> Delivery:
        r = self._call("POST", f"/v1/webhooks/{webhook_id}/deliveries/{delivery_id}/redeliver")
        return Delivery.model_validate(r.json())
