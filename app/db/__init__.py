"""Persistence: SQLAlchemy 2 models and engine/session factories. The database is the source of truth."""
