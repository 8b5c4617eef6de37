"""Job status reads coalesced into one database round trip (``GET /v1/jobs/{id}``).

An MES polls the status of every open job; with a few hundred polls in flight, one indexed
query per request (plus the API-key lookup, plus a thread hop for each) made the requests
queue behind each other: measured 200 concurrent polls at p99 ≈ 1 s on 2 cores. Here the
polls that arrive while a query is running wait for the next one, and each query answers
all of them: one statement joins the keys (by digest) with the asked-for jobs of their
tenants (by id), both indexed, in a worker thread so the event loop keeps accepting
requests.

Nothing is cached: every answer comes from a query that started after its request arrived,
so a revoked key is refused and a status change is seen exactly as with a query per request.
A lone request is not delayed: it is sent as soon as it arrives (the batch is whatever is
waiting when the previous query returns).
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass
from typing import Any

import orjson
from sqlalchemy import Engine, String, Text, and_, any_, bindparam, cast, select
from sqlalchemy.dialects.postgresql import ARRAY
from sqlalchemy.exc import DBAPIError

from app.db.models import ApiKey, JobRow, Tenant
from app.schemas.jobs import JobError, JobOut, job_links

__all__ = ["STATUS_COLUMNS", "JobStatusReader", "StatusAnswer", "status_document"]

# JSON columns come as their stored text. Free-form ones go into the document as is
# (``orjson.Fragment``; decoding and re-encoding them was a quarter of a poll's cost); the
# error, which has a schema (defaults filled, unknown keys dropped), goes through ``JobError``.
_JSON_COLUMNS = frozenset({"options", "versions", "error"})
_RAW_JSON = frozenset({"options", "versions"})

# every JobRow column the status document shows (not the cell snapshot or the claim token)
_COLUMNS = (
    JobRow.id,
    JobRow.tenant_id,
    JobRow.status,
    JobRow.assembly_id,
    JobRow.cell_id,
    JobRow.level,
    JobRow.percent,
    JobRow.level_percent,
    JobRow.message,
    JobRow.error,
    JobRow.cancel_requested,
    JobRow.attempts,
    JobRow.worker,
    JobRow.seed,
    JobRow.options,
    JobRow.versions,
    JobRow.created_at,
    JobRow.started_at,
    JobRow.heartbeat_at,
    JobRow.finished_at,
    JobRow.external_id,
    JobRow.priority,
    JobRow.planned_start,
)
STATUS_COLUMNS = tuple(cast(c, Text).label(c.key) if c.key in _JSON_COLUMNS else c for c in _COLUMNS)
_FIELDS = tuple(n for n in JobOut.model_fields if n != "links")


JobValues = tuple[Any, ...]
"""A job's ``STATUS_COLUMNS`` values, in that order."""

_POS = {c.key: i for i, c in enumerate(_COLUMNS)}
_FIELD_POS = tuple((name, _POS[name]) for name in _FIELDS)
_ID, _TENANT = _POS["id"], _POS["tenant_id"]


def status_document(job: JobValues) -> bytes:
    """The ``JobOut`` JSON of a job's ``STATUS_COLUMNS`` values, same fields in the same
    order (a test compares it with ``JobOut``'s own serialisation), without building the model."""
    doc: dict[str, Any] = {}
    for name, i in _FIELD_POS:
        value = job[i]
        if value is not None and name in _JSON_COLUMNS:
            if name in _RAW_JSON:
                value = orjson.Fragment(value)
            else:  # stored JSON null (the worker clearing it) is None, as in the model
                error = orjson.loads(value)
                value = None if error is None else JobError.model_validate(error).model_dump(mode="json")
        doc[name] = value
    doc["links"] = job_links(job[_ID])
    return orjson.dumps(doc, option=orjson.OPT_UTC_Z)


@dataclass(frozen=True)
class StatusAnswer:
    """What one read found: the key's tenant (None: the key is not valid) and the job row
    (None: no such job *of that tenant*, so another tenant's ids look absent)."""

    tenant_id: str | None
    job: JobValues | None


@dataclass
class _Waiting:
    digest: str | None  # None: authentication is disabled (the default tenant)
    job_id: str
    future: asyncio.Future[StatusAnswer]


class JobStatusReader:
    """Coalesces concurrent status reads of one event loop; ``max_batch`` bounds one query."""

    def __init__(self, engine: Engine, default_tenant: str, max_batch: int = 500) -> None:
        self._engine = engine
        self._default_tenant = default_tenant
        self._max_batch = max_batch
        self._waiting: list[_Waiting] = []
        self._draining = False
        self._loop: asyncio.AbstractEventLoop | None = None
        self._task: asyncio.Task[None] | None = None
        # built once: each valid key with the asked-for jobs of its tenant (if any), one statement
        self._by_key = (
            select(ApiKey.key_hash, ApiKey.tenant_id.label("key_tenant"), *STATUS_COLUMNS)
            .select_from(ApiKey)
            .outerjoin(JobRow, and_(JobRow.tenant_id == ApiKey.tenant_id, _among(engine, JobRow.id, "ids")))
            .where(_among(engine, ApiKey.key_hash, "digests"), ApiKey.revoked_at.is_(None))
        )
        self._default = select(Tenant.id).where(Tenant.name == bindparam("name"))
        self._of_tenant = select(*STATUS_COLUMNS).where(
            JobRow.tenant_id == bindparam("tenant"), _among(engine, JobRow.id, "ids")
        )

    def close(self) -> None:
        self._engine.dispose()

    async def read(self, digest: str | None, job_id: str) -> StatusAnswer:
        """The tenant of the key with SHA-256 ``digest`` and its job ``job_id``."""
        loop = asyncio.get_running_loop()
        if loop is not self._loop:  # a new loop (tests start one per client): nothing of the old one survives
            self._loop, self._waiting, self._draining = loop, [], False
        item = _Waiting(digest, job_id, loop.create_future())
        self._waiting.append(item)
        if not self._draining:
            self._draining = True
            self._task = loop.create_task(self._drain())  # kept: the loop holds tasks weakly
        return await item.future

    async def _drain(self) -> None:
        try:
            while self._waiting:
                batch = self._waiting[: self._max_batch]
                del self._waiting[: self._max_batch]
                try:
                    tenants, jobs = await asyncio.to_thread(self._query, batch)
                except Exception as err:  # every waiting request gets the error (a 500 / 503)
                    for item in batch:
                        if not item.future.done():
                            item.future.set_exception(err)
                    continue
                for item in batch:
                    tenant = tenants.get(item.digest)
                    job = jobs.get(item.job_id)
                    if job is not None and job[_TENANT] != tenant:
                        job = None
                    if not item.future.done():  # the request may have been cancelled (client gone)
                        item.future.set_result(StatusAnswer(tenant, job))
        finally:
            self._draining = False

    def _query(self, batch: list[_Waiting]) -> tuple[dict[str | None, str], dict[str, JobValues]]:
        try:
            return self._query_once(batch)
        except DBAPIError as err:
            if not err.connection_invalidated:  # the database restarted since the last read: once more
                raise
            return self._query_once(batch)

    def _query_once(self, batch: list[_Waiting]) -> tuple[dict[str | None, str], dict[str, JobValues]]:
        digests = sorted({i.digest for i in batch if i.digest is not None})
        ids = sorted({i.job_id for i in batch})
        tenants: dict[str | None, str] = {}
        jobs: dict[str, JobValues] = {}
        with self._engine.connect() as c:
            if digests:
                # plain tuples by position (a row's attribute lookup cost a fifth of a poll):
                # key_hash, key_tenant, then STATUS_COLUMNS
                for key_hash, key_tenant, *job in c.execute(self._by_key, {"digests": digests, "ids": ids}):
                    tenants[key_hash] = key_tenant
                    if job[_ID] is not None:
                        jobs[job[_ID]] = tuple(job)
            if any(i.digest is None for i in batch):  # authentication disabled: the default tenant
                default = c.execute(self._default, {"name": self._default_tenant}).scalar()
                if default is not None:
                    tenants[None] = default
                    for row in c.execute(self._of_tenant, {"tenant": default, "ids": ids}):
                        jobs.setdefault(row[_ID], tuple(row))
        return tenants, jobs


def _among(engine: Engine, column: Any, name: str) -> Any:
    """``column`` is one of the list parameter ``name``. PostgreSQL gets ``= ANY(array)``: one
    SQL text whatever the list's length, so the driver's and the server's statement caches
    hit (an ``IN (...)`` list makes a new text for every batch size)."""
    if engine.dialect.name == "postgresql":
        return column == any_(bindparam(name, type_=ARRAY(String)))
    return column.in_(bindparam(name, expanding=True))
