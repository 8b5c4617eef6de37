"""Per-process service context: settings, database, file store, import pool and job publisher."""

from __future__ import annotations

import threading
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

from celery import Celery
from fastapi import Request
from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from app.db.session import make_engine, make_sessionmaker
from app.settings import Settings
from app.storage import FileStore


@dataclass
class ServiceContext:
    settings: Settings
    engine: Engine
    sessions: sessionmaker[Session]
    store: FileStore
    celery: Celery
    _pool: ProcessPoolExecutor | None = field(default=None, repr=False)
    _pool_lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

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

    def import_pool(self) -> ProcessPoolExecutor:
        """The process pool reading uploads (created on first use)."""
        from app.importer import make_pool

        with self._pool_lock:
            if self._pool is None:
                self._pool = make_pool(self.settings.import_processes)
            return self._pool

    def reset_import_pool(self) -> None:
        with self._pool_lock:
            if self._pool is not None:
                self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def close(self) -> None:
        self.reset_import_pool()
        self.engine.dispose()


def get_context(request: Request) -> ServiceContext:
    ctx: ServiceContext = request.app.state.ctx
    return ctx
