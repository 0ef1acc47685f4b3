"""Jobs that clients start on their datasets: training a detector version, and
evaluating one (its report and plots stored as an evaluation).

Each ``plan_*`` function validates the request, adds the job's row to the session and
returns it with a ``start`` callable. The caller commits, then calls ``start`` (the
endpoints run it as a background task, after the response), so a task is only ever
submitted for a committed job.
"""

from __future__ import annotations

import shutil
import uuid
from collections.abc import Callable
from dataclasses import asdict

from sqlalchemy.orm import Session

from app.blobstore import BlobStore
from app.dispatcher import Dispatcher
from app.errors import RejectedError
from app.repositories import jobs as jobs_repo
from app.services.datasets import dataset_task_input, get_dataset
from app.services.detectors import check_name_kind, detector_file, find_detector, registering
from app.settings import Settings, with_service_defaults
from app.tables import EvaluationRow, JobRow
from workers.detectors import AS_TRAINED, PROTOCOLS, DetectionOptions
from workers.tasks import check_training_options, evaluate_on_items, train_on_items

TRAINING_JOB = "train-detector"
EVALUATION_JOB = "evaluate-detector"


def _new_job(session: Session, kind: str, params: dict) -> JobRow:
    job = JobRow(id=uuid.uuid4().hex, kind=kind, status=jobs_repo.RUNNING, params=params)
    session.add(job)
    session.flush()
    return job


def plan_training(
    session: Session,
    blobs: BlobStore,
    settings: Settings,
    dispatcher: Dispatcher,
    dataset_name: str,
    detector_name: str,
    seed: int,
    options: dict,
) -> tuple[JobRow, Callable[[], None]]:
    """A job training the next version of ``detector_name`` on dataset
    ``dataset_name`` (the items not marked ``test``) with ``seed`` and
    training ``options`` (:func:`~workers.tasks.train_on_items`) over the service's
    (:func:`~app.settings.with_service_defaults`)."""
    options = with_service_defaults(options)
    try:
        check_training_options(options)
    except ValueError as exc:
        raise RejectedError(f"options: {exc}") from None
    check_name_kind(session, detector_name, "detector")
    dataset = get_dataset(session, dataset_name)
    folder, items = dataset_task_input(session, blobs, settings, dataset)
    params = {
        "dataset": dataset.name,
        "items": len(items),
        "detector": detector_name,
        "seed": seed,
        "options": options,
    }
    job = _new_job(session, TRAINING_JOB, params)
    args = (folder, items, dataset.n_views, str(settings.detector_dir), seed, options)
    on_success = registering(detector_name)
    return job, lambda: dispatcher.start_job(job.id, train_on_items, args, on_success)


def plan_evaluation(
    session: Session,
    blobs: BlobStore,
    settings: Settings,
    dispatcher: Dispatcher,
    detector_reference: str,
    dataset_name: str,
    split: str | None,
    protocol: str,
    options: DetectionOptions = AS_TRAINED,
) -> tuple[JobRow, Callable[[], None]]:
    """A job evaluating ``detector_reference`` (``NAME`` or ``NAME:VERSION``) on dataset
    ``dataset_name``'s ``split`` (None: ``test`` when marked, else every item) by
    ``protocol`` (:data:`~workers.detectors.PROTOCOLS`) with ``options``; it stores an
    evaluation."""
    if protocol not in PROTOCOLS:
        raise RejectedError(f"protocol: {protocol!r} is not one of {', '.join(PROTOCOLS)}")
    detector = find_detector(session, detector_reference)
    dataset = get_dataset(session, dataset_name)
    folder, items = dataset_task_input(session, blobs, settings, dataset)
    if split is not None and not any(item["split"] == split for item in items):
        raise RejectedError(f"split: dataset {dataset.name} has no {split} items")
    name = f"{detector.name}:{detector.version}"
    params = {"detector": name, "dataset": dataset.name, "split": split, "protocol": protocol}
    params["options"] = {**asdict(options), "skip_gates": list(options.skip_gates)}
    job = _new_job(session, EVALUATION_JOB, params)
    out_dir = settings.data_dir / "evaluations" / job.id
    detector_id, dataset_id = detector.id, dataset.id

    def record(session: Session, job: JobRow, report: dict) -> dict:
        plots = {png.name: blobs.put(png.read_bytes()) for png in sorted(out_dir.glob("*.png"))}
        row = EvaluationRow(
            detector_id=detector_id,
            dataset_id=dataset_id,
            split=report["dataset"]["split"],
            protocol=protocol,
            report=report,
            plots=plots,
            job_id=job.id,
        )
        session.add(row)
        session.flush()
        shutil.rmtree(out_dir, ignore_errors=True)  # the plots are blobs now
        return {"evaluation_id": row.id, "map": report["map"]}

    args = (
        str(detector_file(settings, detector)),
        name,
        folder,
        items,
        dataset.n_views,
        str(out_dir),
        split,
    )
    args = (*args, protocol, options)
    return job, lambda: dispatcher.start_job(job.id, evaluate_on_items, args, record)
