"""Celery workers: one task per planning job, running ``planning_core.pipeline.plan``."""
