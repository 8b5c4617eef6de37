"""Engine and session factories (one engine per process; sessions are short-lived)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.orm import Session, sessionmaker


def make_engine(url: str, **kwargs: Any) -> Engine:
    """Engine for ``url``; SQLite gets WAL + a busy timeout so the API and workers can share it.
    ``kwargs`` go to ``create_engine`` (pool and isolation settings)."""
    if url.startswith("sqlite"):
        kwargs.pop("pool_size", None)
        engine = create_engine(url, connect_args={"timeout": 30, "check_same_thread": False}, **kwargs)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn, _record):  # type: ignore[no-untyped-def]
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()

        return engine
    return create_engine(url, **({"pool_pre_ping": True, "pool_size": 10, "max_overflow": 20} | kwargs))


def make_read_engine(url: str) -> Engine:
    """A one-connection engine for single-statement reads: autocommit (no BEGIN / ROLLBACK
    round trips) and no ping before each use (a dropped connection fails the statement,
    which the caller retries once on a fresh connection)."""
    return make_engine(url, pool_size=1, max_overflow=4, pool_pre_ping=False, isolation_level="AUTOCOMMIT")


def make_sessionmaker(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(engine, expire_on_commit=False)


@contextmanager
def transaction(factory: sessionmaker[Session]) -> Iterator[Session]:
    """A session whose work is committed on success and rolled back on any exception."""
    with factory() as session, session.begin():
        yield session
