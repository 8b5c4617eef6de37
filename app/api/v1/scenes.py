"""glTF exports: ``GET /v1/assemblies/{id}/model.glb`` and ``GET /v1/jobs/{id}/animation.glb``.

Frames and node layout are described in :mod:`app.scene_export` (metres; the root node turns
the service's +z-up frame into glTF's +y-up).
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response

from app.api.v1.common import document_response, etag_for, not_modified, problems
from app.auth import Ctx, TenantId
from app.scene_sources import animation_in_pool, model_in_pool
from app.services import assemblies, jobs
from app.services import scenes as service

router = APIRouter(tags=["exports"])

_GLB: dict[int | str, dict[str, Any]] = {
    200: {"content": {service.GLB: {}}, "description": "binary glTF 2.0; ETag set"},
    304: {"description": "not modified (If-None-Match)"},
}


@router.get(
    "/assemblies/{assembly_id}/model.glb",
    responses={**_GLB, **problems(404)},
    response_class=Response,
    summary="The assembly as binary glTF: parts as named nodes under their sub-assembly nodes",
    description="Metres, assembly frame (+z up) under a root node `assembly` that turns it to glTF's "
    "+y up. Each part node is named as the part and carries `extras` {part, name, kind, tool, "
    "subassembly, fastener_type, contacts, fastened_by, fastens} (the relations by part name, from "
    "the structure analysis with default options); materials colour parts by kind (fastener, base, "
    "regular).",
)
def assembly_model(ctx: Ctx, tenant: TenantId, assembly_id: str, request: Request) -> Response:
    with ctx.sessions() as s:
        row = assemblies.get_owned(s, tenant, assembly_id)
    key = service.model_digest(row)
    if not_modified(request, etag_for(key)):
        return document_response(request, b"", key, service.GLB)
    data = service.export(ctx, key, row, model_in_pool)
    return document_response(request, data, key, service.GLB, filename=f"{assembly_id}.glb")


@router.get(
    "/jobs/{job_id}/animation.glb",
    responses={**_GLB, **problems(404, 409)},
    response_class=Response,
    summary="The planned disassembly as an animated binary glTF (length = the makespan)",
    description="Metres, cell frame (+z up) under a root node `cell` turned to glTF's +y up: node "
    "`stage` turns with the schedule's pose adjustments, `product` holds the part nodes (as in "
    "model.glb), each planned part moving along its removal direction during its disassembly task "
    "and then hidden (scale 0), `tcp:<arm>` markers follow each arm's tool centre point and "
    "`arm:<arm>/<link>` nodes the arms' links (forward kinematics of the planned trajectories). One "
    "animation `disassembly` in schedule seconds: its length is the makespan.",
)
def job_animation(ctx: Ctx, tenant: TenantId, job_id: str, request: Request) -> Response:
    with ctx.sessions() as s:
        job = jobs.get_owned(s, tenant, job_id)
        res = jobs.result_of(s, tenant, job_id, "schedule")
        row = assemblies.get_owned(s, tenant, job.assembly_id)
        plan, plan_sha, cell_config = res.plan, res.plan_sha256, dict(job.cell_config)
    key = service.animation_digest(row, plan_sha, cell_config)
    if not_modified(request, etag_for(key)):
        return document_response(request, b"", key, service.GLB)
    data = service.export(ctx, key, row, animation_in_pool, plan, cell_config)
    return document_response(request, data, key, service.GLB, filename=f"{job_id}-animation.glb")
