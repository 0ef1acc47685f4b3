"""``/v1/jobs``: the long tasks of the worker pool (trainings, evaluations), and
cancelling one."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated

from fastapi import APIRouter, BackgroundTasks, Path, Query, Request, Response

from app.api.deps import DispatcherDep, SessionDep
from app.errors import ConflictError, NotFoundError
from app.repositories import jobs as jobs_repo
from app.schemas import ErrorMessage, JobPublic, JobsPublic

router = APIRouter(prefix="/jobs", tags=["jobs"])


def accept_job(
    job,
    start: Callable[[], None],
    background: BackgroundTasks,
    request: Request,
    response: Response,
) -> JobPublic:
    """The 202 answer to a request that started ``job``: ``start`` runs after the
    response, so after the commit (a task only ever runs for a stored job); Location
    names the job."""
    background.add_task(start)
    response.headers["Location"] = str(request.url_for("get_job", job_id=job.id))
    return JobPublic.model_validate(job)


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


JobId = Annotated[str, Path(pattern="^[0-9a-f]{32}$", description="Job id.")]
_NOT_FOUND = {404: {"model": ErrorMessage, "description": "No job with this id."}}


def _get(session, job_id: str):
    row = jobs_repo.get(session, job_id)
    if row is None:
        raise NotFoundError(f"no job with id {job_id}")
    return row


@router.get("/{job_id}", summary="A job's status, result or error", responses=_NOT_FOUND)
def get_job(job_id: JobId, session: SessionDep) -> JobPublic:
    return JobPublic.model_validate(_get(session, job_id))


@router.post(
    "/{job_id}/cancel",
    summary="Cancel a running job",
    description="The job ends failed, 'cancelled: a client cancelled it'; a task already "
    "running on a worker finishes there (Dask cannot stop it) and its result is dropped. "
    "Answers the job as it is after the cancel.",
    responses={
        **_NOT_FOUND,
        409: {"model": ErrorMessage, "description": "The job has finished (or did first)."},
    },
)
def cancel_job(job_id: JobId, session: SessionDep, dispatcher: DispatcherDep) -> JobPublic:
    row = _get(session, job_id)
    if row.status != jobs_repo.RUNNING:
        raise ConflictError(f"job {job_id} has already finished ({row.status})")
    session.commit()  # no transaction open while the watcher records the cancel
    dispatcher.cancel(job_id)
    session.refresh(row)
    if row.status == jobs_repo.SUCCEEDED:
        raise ConflictError(f"job {job_id} finished before it could be cancelled")
    return JobPublic.model_validate(row)
