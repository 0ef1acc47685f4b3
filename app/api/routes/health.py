"""Liveness and readiness probes."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException

from app.api.deps import BlobStoreDep, DispatcherDep, EngineDep
from app.schemas import ErrorMessage, HealthStatus
from app.services.readiness import readiness_problems

router = APIRouter(prefix="/health", tags=["health"])


@router.get("/live", summary="The process answers")
async def live() -> HealthStatus:
    return HealthStatus()


@router.get(
    "/ready",
    summary="The database is reachable and migrated, the blob store is writable and the "
    "worker pool has workers",
    responses={503: {"model": ErrorMessage, "description": "Not ready; detail says why."}},
)
def ready(engine: EngineDep, blobs: BlobStoreDep, dispatcher: DispatcherDep) -> HealthStatus:
    problems = readiness_problems(engine, blobs, dispatcher)
    if problems:
        raise HTTPException(status_code=503, detail="; ".join(problems))
    return HealthStatus()
