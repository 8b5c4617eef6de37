"""Per-process service context: settings, database, file store, import pool and job publisher."""

from __future__ import annotations

import threading
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

from celery import Celery
from fastapi import Request
from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from app.db.session import make_engine, make_read_engine, make_sessionmaker
from app.services.status_reads import JobStatusReader
from app.settings import Settings
from app.storage import FileStore

DEFAULT_TENANT = "default"  # the tenant of a key-less request when authentication is disabled


@dataclass
class ServiceContext:
    settings: Settings
    engine: Engine
    sessions: sessionmaker[Session]
    store: FileStore
    celery: Celery
    # two lanes of reader processes: uploads up to ``import_small_bytes`` never wait behind a
    # large one (a 2000-part ZIP reads for tens of seconds)
    _pools: dict[str, ProcessPoolExecutor] = field(default_factory=dict, repr=False)
    _pool_lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    _status_reader: JobStatusReader | None = field(default=None, repr=False)

    @classmethod
    def build(cls, settings: Settings) -> ServiceContext:
        from app.publish import make_celery

        settings.ensure_dirs()
        engine = make_engine(settings.resolved_database_url)
        return cls(
            settings=settings,
            engine=engine,
            sessions=make_sessionmaker(engine),
            store=FileStore(settings.resolved_storage_dir),
            celery=make_celery(settings),
        )

    @property
    def status_reader(self) -> JobStatusReader:
        """Coalesces the concurrent ``GET /v1/jobs/{id}`` reads (made on first use)."""
        if self._status_reader is None:
            read_engine = make_read_engine(self.settings.resolved_database_url)
            self._status_reader = JobStatusReader(read_engine, DEFAULT_TENANT)
        return self._status_reader

    def import_pool(self, lane: str = "small") -> ProcessPoolExecutor:
        """The process pool of ``lane`` ("small" or "large") reading uploads (made on first use)."""
        from app.importer import make_pool

        with self._pool_lock:
            pool = self._pools.get(lane)
            if pool is None:
                pool = self._pools[lane] = make_pool(self.settings.import_processes)
            return pool

    def reset_import_pool(self, lane: str | None = None, kill: bool = False) -> None:
        """Drop the pool of ``lane`` (None: every lane). ``kill``: end its reader processes now
        (an import past its timeout must not go on using a core)."""
        with self._pool_lock:
            lanes = list(self._pools) if lane is None else [lane]
            for name in lanes:
                pool = self._pools.pop(name, None)
                if pool is None:
                    continue
                if kill:
                    # ProcessPoolExecutor cannot cancel a running call (Python 3.14 adds
                    # terminate_workers); its processes are terminated directly
                    for proc in list(getattr(pool, "_processes", {}).values()):
                        proc.terminate()
                pool.shutdown(wait=False, cancel_futures=True)

    def close(self) -> None:
        self.reset_import_pool(kill=True)
        self.engine.dispose()
        if self._status_reader is not None:
            self._status_reader.close()


async def get_context(request: Request) -> ServiceContext:
    # async: FastAPI would run a plain function in its thread pool, a hop per request
    ctx: ServiceContext = request.app.state.ctx
    return ctx
