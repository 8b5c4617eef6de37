"""Version 1 of the API, mounted under ``/v1``."""

from fastapi import APIRouter

from app.api.v1 import assemblies, assembly_lookup, cells, jobs, scenes, schedule_exports, webhooks

router = APIRouter(prefix="/v1")
router.include_router(assemblies.router)
router.include_router(assembly_lookup.router)
router.include_router(cells.router)
router.include_router(jobs.router)
router.include_router(schedule_exports.router)
router.include_router(webhooks.router)
router.include_router(scenes.router)
