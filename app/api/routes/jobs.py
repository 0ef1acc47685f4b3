"""``/v1/jobs``: the long tasks of the worker pool (training the default detector)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query

from app.api.deps import SessionDep
from app.errors import NotFoundError
from app.repositories import jobs as jobs_repo
from app.schemas import ErrorMessage, JobPublic, JobsPublic

router = APIRouter(prefix="/jobs", tags=["jobs"])


@router.get("", summary="List jobs, newest first")
def list_jobs(
    session: SessionDep,
    limit: Annotated[int, Query(ge=1, le=1000, description="Page size.")] = 100,
    offset: Annotated[int, Query(ge=0, description="Jobs to skip.")] = 0,
) -> JobsPublic:
    rows = jobs_repo.list_page(session, limit=limit, offset=offset)
    return JobsPublic(
        data=[JobPublic.model_validate(r) for r in rows], count=jobs_repo.count(session)
    )


@router.get(
    "/{job_id}",
    summary="A job's status, result or error",
    responses={404: {"model": ErrorMessage, "description": "No job with this id."}},
)
def get_job(
    job_id: Annotated[str, Path(pattern="^[0-9a-f]{32}$", description="Job id.")],
    session: SessionDep,
) -> JobPublic:
    row = jobs_repo.get(session, job_id)
    if row is None:
        raise NotFoundError(f"no job with id {job_id}")
    return JobPublic.model_validate(row)
