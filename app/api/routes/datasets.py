"""``/v1/datasets``: named sets of annotated scans (LabelMe items), and training a
detector on one (a job)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, BackgroundTasks, Path, Request, Response

from app.api.deps import BlobStoreDep, DispatcherDep, SessionDep, SettingsDep
from app.api.routes.jobs import accept_job
from app.errors import NotFoundError
from app.repositories import datasets as datasets_repo
from app.schemas import (
    DatasetCreate,
    DatasetItemCreate,
    DatasetItemPublic,
    DatasetItemsPublic,
    DatasetPublic,
    DatasetsPublic,
    ErrorMessage,
    JobPublic,
    TrainingCreate,
)
from app.services.dataset_jobs import plan_training
from app.services.datasets import (
    DATASET_NAME_PATTERN,
    ITEM_NAME_PATTERN,
    create_dataset,
    dataset_counts,
    get_dataset,
    item_labels,
    put_item,
)

router = APIRouter(prefix="/datasets", tags=["datasets"])

DatasetName = Annotated[str, Path(pattern=f"^{DATASET_NAME_PATTERN}$", description="Dataset name.")]
ItemName = Annotated[
    str, Path(pattern=f"^{ITEM_NAME_PATTERN}$", description="Item name (a file stem).")
]
_NO_DATASET = {404: {"model": ErrorMessage, "description": "No such dataset."}}
_REJECTED = {422: {"model": ErrorMessage, "description": "Rejected; nothing stored."}}


def _public(session, row) -> DatasetPublic:
    return DatasetPublic(
        name=row.name,
        n_views=row.n_views,
        created_at=row.created_at,
        **dataset_counts(session, row),
    )


@router.put(
    "/{name}",
    status_code=201,
    summary="Create a dataset (201), or find the one of that name (200)",
    description='An optional JSON body `{"n_views": V}` says how many views per class its '
    "annotations count (`view=K`, K in 0..V-1; default 12, DUT-3-D's).",
    responses={
        200: {"model": DatasetPublic, "description": "It existed."},
        409: {"model": ErrorMessage, "description": "It exists with another n_views."},
    },
)
def create_named_dataset(
    name: DatasetName,
    response: Response,
    session: SessionDep,
    body: DatasetCreate | None = None,
) -> DatasetPublic:
    row, created = create_dataset(session, name, (body or DatasetCreate()).n_views)
    response.status_code = 201 if created else 200
    return _public(session, row)


@router.get("", summary="Every dataset, by name")
def list_datasets(session: SessionDep) -> DatasetsPublic:
    rows = datasets_repo.list_all(session)
    return DatasetsPublic(data=[_public(session, r) for r in rows], count=len(rows))


@router.get("/{name}", summary="A dataset's counts", responses=_NO_DATASET)
def get_named_dataset(name: DatasetName, session: SessionDep) -> DatasetPublic:
    return _public(session, get_dataset(session, name))


@router.put(
    "/{name}/items/{item}",
    status_code=201,
    summary="Add an annotated scan to a dataset (201), or replace the item (200)",
    description="The scan must be stored (POST /v1/scans); the annotation must be LabelMe "
    "of the scan's image size (n_beam rows, n_rot columns) with every box inside it. "
    "Labels no detector class names are kept and counted.",
    responses={
        200: {"model": DatasetItemPublic, "description": "Replaced."},
        **_NO_DATASET,
        **_REJECTED,
    },
)
def put_dataset_item(
    name: DatasetName,
    item: ItemName,
    body: DatasetItemCreate,
    response: Response,
    session: SessionDep,
) -> DatasetItemPublic:
    dataset = get_dataset(session, name)
    row, created = put_item(session, dataset, item, body.scan_id, body.annotation, body.split)
    response.status_code = 201 if created else 200
    return DatasetItemPublic.from_row(row, item_labels(row), annotation=False)


@router.get("/{name}/items", summary="A dataset's items, by name", responses=_NO_DATASET)
def list_dataset_items(name: DatasetName, session: SessionDep) -> DatasetItemsPublic:
    rows = datasets_repo.items(session, get_dataset(session, name).id)
    data = [DatasetItemPublic.from_row(r, item_labels(r), annotation=False) for r in rows]
    return DatasetItemsPublic(data=data, count=len(rows))


@router.get(
    "/{name}/items/{item}",
    summary="One item, with its LabelMe annotation",
    responses={404: {"model": ErrorMessage, "description": "No such dataset or item."}},
)
def get_dataset_item(name: DatasetName, item: ItemName, session: SessionDep) -> DatasetItemPublic:
    row = datasets_repo.get_item(session, get_dataset(session, name).id, item)
    if row is None:
        raise NotFoundError(f"dataset {name} has no item {item}")
    return DatasetItemPublic.from_row(row, item_labels(row), annotation=True)


@router.post(
    "/{name}/trainings",
    status_code=202,
    summary="Train the next version of a detector on the dataset (a job)",
    description="Trains on the dataset's items not marked test (every item when none is), as "
    "`scandet train` does; the new version is registered when the job succeeds. Location "
    "names the job.",
    responses={
        **_NO_DATASET,
        **_REJECTED,
        409: {"model": ErrorMessage, "description": "The detector name holds recognizers."},
    },
)
def train_on_dataset(
    name: DatasetName,
    body: TrainingCreate,
    request: Request,
    response: Response,
    background: BackgroundTasks,
    session: SessionDep,
    blobs: BlobStoreDep,
    settings: SettingsDep,
    dispatcher: DispatcherDep,
) -> JobPublic:
    job, start = plan_training(
        session, blobs, settings, dispatcher, name, body.detector, body.seed, body.options
    )
    return accept_job(job, start, background, request, response)
