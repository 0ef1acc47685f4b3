"""``/v1/evaluations``: evaluating a detector version on a dataset (a job), and the
stored reports and PR plots."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, BackgroundTasks, Path, Request, Response

from app.api.deps import BlobStoreDep, DispatcherDep, SessionDep, SettingsDep
from app.api.params import BINARY_SCHEMA
from app.api.routes.jobs import accept_job
from app.blobstore import BlobCorruptedError, BlobNotFoundError
from app.errors import NotFoundError, StorageIntegrityError
from app.repositories import evaluations as evaluations_repo
from app.schemas import (
    ErrorMessage,
    EvaluationCreate,
    EvaluationPublic,
    EvaluationsPublic,
    JobPublic,
)
from app.services.dataset_jobs import plan_evaluation
from app.tables import DatasetRow, DetectorRow, EvaluationRow

router = APIRouter(prefix="/evaluations", tags=["evaluations"])

EvaluationId = Annotated[int, Path(ge=1, description="Evaluation id.")]
_NOT_FOUND = {404: {"model": ErrorMessage, "description": "No such evaluation."}}


def _public(session, row: EvaluationRow, report: bool) -> EvaluationPublic:
    detector = session.get(DetectorRow, row.detector_id)
    dataset = session.get(DatasetRow, row.dataset_id)
    name = f"{detector.name}:{detector.version}"
    return EvaluationPublic.from_row(row, name, dataset.name, report)


def _get(session, evaluation_id: int) -> EvaluationRow:
    row = evaluations_repo.get(session, evaluation_id)
    if row is None:
        raise NotFoundError(f"no evaluation {evaluation_id}")
    return row


@router.post(
    "",
    status_code=202,
    summary="Evaluate a detector on a dataset (a job)",
    description="As `scandet evaluate`: AP per class (and view) by the paper's rule, on "
    "whole scans, the paper's cropped objects, or those crops with the detector's gates. "
    "The job's result names the evaluation. "
    "Location names the job.",
    responses={
        404: {"model": ErrorMessage, "description": "No such detector or dataset."},
        422: {"model": ErrorMessage, "description": "Empty dataset or split."},
        503: {"model": ErrorMessage, "description": "The default detector is not ready."},
    },
)
def evaluate_detector(
    body: EvaluationCreate,
    request: Request,
    response: Response,
    background: BackgroundTasks,
    session: SessionDep,
    blobs: BlobStoreDep,
    settings: SettingsDep,
    dispatcher: DispatcherDep,
) -> JobPublic:
    job, start = plan_evaluation(
        session,
        blobs,
        settings,
        dispatcher,
        body.detector,
        body.dataset,
        body.split,
        body.protocol,
        body.options(),
    )
    return accept_job(job, start, background, request, response)


@router.get("", summary="Every evaluation, newest first (without reports)")
def list_evaluations(session: SessionDep) -> EvaluationsPublic:
    rows = evaluations_repo.list_all(session)
    return EvaluationsPublic(data=[_public(session, r, False) for r in rows], count=len(rows))


@router.get("/{evaluation_id}", summary="An evaluation with its report", responses=_NOT_FOUND)
def get_evaluation(evaluation_id: EvaluationId, session: SessionDep) -> EvaluationPublic:
    return _public(session, _get(session, evaluation_id), True)


@router.get(
    "/{evaluation_id}/plots/{plot}",
    summary="A PR plot of an evaluation (pr.png; pr_views.png for a multiview detector)",
    response_class=Response,
    responses={
        200: {"content": {"image/png": {"schema": BINARY_SCHEMA}}, "description": "The PNG."},
        **_NOT_FOUND,
    },
)
def get_evaluation_plot(
    evaluation_id: EvaluationId,
    plot: Annotated[str, Path(pattern=r"^[a-z_]+\.png$")],
    session: SessionDep,
    blobs: BlobStoreDep,
) -> Response:
    row = _get(session, evaluation_id)
    if plot not in row.plots:
        raise NotFoundError(f"evaluation {evaluation_id} has no plot {plot}")
    try:
        data = blobs.get(row.plots[plot])
    except (BlobNotFoundError, BlobCorruptedError) as exc:
        raise StorageIntegrityError(f"the stored plot {plot} cannot be read") from exc
    return Response(content=data, media_type="image/png")
