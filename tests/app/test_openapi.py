import yaml

from app.openapi_export import OPENAPI_PATH, render_openapi_yaml


def test_committed_openapi_matches_the_app():
    committed = OPENAPI_PATH.read_text(encoding="utf-8") if OPENAPI_PATH.exists() else ""
    assert committed == render_openapi_yaml(), (
        f"{OPENAPI_PATH.name} is out of date with the app; regenerate it with "
        "`.venv/bin/python -m app.openapi_export` and commit the result"
    )


def test_operation_ids_are_tag_and_function_name():
    document = yaml.safe_load(render_openapi_yaml())
    ids = {
        operation["operationId"]
        for path in document["paths"].values()
        for operation in path.values()
    }
    assert ids == {
        "health-live",
        "health-ready",
        "scans-upload_scan",
        "scans-list_scans",
        "scans-get_scan",
        "scans-get_scan_image",
        "scans-get_scan_points",
        "detections-detect_in_scan",
        "detections-upload_and_detect",
        "detections-list_detections",
        "detectors-list_detectors",
        "detectors-get_detector",
        "detectors-upload_detector_version",
        "detectors-set_detector_alias",
        "detectors-list_detector_aliases",
        "datasets-create_named_dataset",
        "datasets-list_datasets",
        "datasets-get_named_dataset",
        "datasets-put_dataset_item",
        "datasets-list_dataset_items",
        "datasets-get_dataset_item",
        "datasets-train_on_dataset",
        "evaluations-evaluate_detector",
        "evaluations-list_evaluations",
        "evaluations-get_evaluation",
        "evaluations-get_evaluation_plot",
        "jobs-list_jobs",
        "jobs-get_job",
        "jobs-cancel_job",
        "frames-segment_frame",
        "frames-upload_frame",
        "frames-upload_and_recognize",
        "frames-get_frame",
        "frames-recognize_in_frame",
        "frames-list_recognitions",
    }
