from pathlib import Path

import pytest
from pydantic import ValidationError

from app.settings import GIB, MIB, Settings, get_settings
from workers.tasks import BOOLEAN_OPTIONS


def test_defaults_are_absolute_and_derived_from_data_dir(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    settings = Settings()
    assert settings.data_dir == tmp_path.resolve() / "data"
    assert settings.blob_dir == settings.data_dir / "blobs"
    assert settings.database_url == f"sqlite:///{settings.data_dir / 'scandet.db'}"
    assert (settings.host, settings.port) == ("127.0.0.1", 8000)
    assert settings.max_upload_bytes == 256 * MIB
    assert settings.max_uncompressed_bytes == GIB
    assert settings.sqlite_busy_timeout_ms == 5000


def test_environment_variables_use_the_scandet_prefix(monkeypatch, tmp_path):
    monkeypatch.setenv("SCANDET_DATA_DIR", str(tmp_path / "elsewhere"))
    monkeypatch.setenv("SCANDET_PORT", "9001")
    monkeypatch.setenv("SCANDET_MAX_UPLOAD_BYTES", "1024")
    settings = get_settings()
    assert settings.data_dir == tmp_path / "elsewhere"
    assert settings.blob_dir == tmp_path / "elsewhere" / "blobs"
    assert settings.port == 9001
    assert settings.max_upload_bytes == 1024
    assert get_settings() is settings


def test_explicit_relative_blob_dir_is_resolved(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    assert Settings(blob_dir="b").blob_dir == tmp_path.resolve() / "b"


@pytest.mark.parametrize(
    ("variable", "value", "expected"),
    [
        ("SCANDET_MAX_UPLOAD_BYTES", "0", "greater than 0"),
        ("SCANDET_MAX_UPLOAD_BYTES", "lots", "valid integer"),
        ("SCANDET_MAX_UNCOMPRESSED_BYTES", "-1", "greater than 0"),
        ("SCANDET_PORT", "70000", "less than or equal to 65535"),
        ("SCANDET_SQLITE_BUSY_TIMEOUT_MS", "-5", "greater than or equal to 0"),
        ("SCANDET_DATA_DIR", "", "must not be empty"),
        ("SCANDET_DATABASE_URL", "not a url", "not a valid SQLAlchemy URL"),
        ("SCANDET_DATABASE_URL", "sqlite://", "not an in-memory database"),
        ("SCANDET_BOOTSTRAP_DIFFICULT", "1.5", "less than or equal to 1"),
    ],
)
def test_bad_environment_value_is_a_clear_error(monkeypatch, variable, value, expected):
    monkeypatch.setenv(variable, value)
    with pytest.raises(ValidationError) as caught:
        Settings()
    field = variable.removeprefix("SCANDET_").lower()
    assert field in str(caught.value)
    assert expected in str(caught.value)


def test_data_dir_that_is_a_file_is_refused(tmp_path):
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("x")
    with pytest.raises(ValidationError, match="is not a directory"):
        Settings(data_dir=not_a_dir)


def test_building_settings_touches_nothing_on_disk(tmp_path):
    Settings(data_dir=tmp_path / "new")
    assert not Path(tmp_path / "new").exists()


def test_unknown_default_training_options_are_refused_at_once(make_settings):
    with pytest.raises(
        ValidationError, match=r"unknown training options \['bogus', 'reclassify.x'\]"
    ):
        make_settings(bootstrap_training={"bogus": 1, "n_rounds": 5, "reclassify": {"x": 1}})
    with pytest.raises(ValidationError, match="image_kind must be one of .* got 'rgb'"):
        make_settings(bootstrap_training={"image_kind": "rgb"})


def test_default_training_options_go_over_the_services_defaults(make_settings):
    service = {
        "image_kind": "bearing_angle+depth+height",
        "probes": True,
        "n_rounds": 600,
        "learning_rate": 0.25,
        "calibrate": True,
        "mirror_average": True,
        "mirror_scans": True,
    }
    assert make_settings().bootstrap_training == service
    # The image and the probes go together: probes only with a height channel unless
    # set, and without probes session 18's two channels.
    ba = {"image_kind": "bearing_angle"}
    assert make_settings(bootstrap_training=ba).bootstrap_training == {
        **service,
        **ba,
        "probes": False,
    }
    plain = make_settings(bootstrap_training={"probes": False}).bootstrap_training
    assert plain == {**service, "image_kind": "bearing_angle+depth", "probes": False}
    steps = {"image_kind": "bearing_angle+depth", "probes": True}
    assert make_settings(bootstrap_training=steps).bootstrap_training == {**service, **steps}
    with pytest.raises(ValidationError, match="image_kind must be one of .* got \\['x'\\]"):
        make_settings(bootstrap_training={"image_kind": ["x"]})
    # Rounds and shrinkage go together: setting one gives the paper's other (150 rounds
    # at 0.25 would seldom reach the peak threshold).
    rounds = make_settings(bootstrap_training={"n_rounds": 5}).bootstrap_training
    assert rounds == {**service, "n_rounds": 5, "learning_rate": 1.0}
    rate = make_settings(bootstrap_training={"learning_rate": 0.5}).bootstrap_training
    assert rate == {**service, "n_rounds": 150, "learning_rate": 0.5}
    both = {"n_rounds": 300, "learning_rate": 0.5, "calibrate": False}
    assert make_settings(bootstrap_training=both).bootstrap_training == {**service, **both}


def test_multiview_trainings_are_not_mirror_averaged(make_settings):
    """A view's mirror is another view: a multiview training leaves the service's
    mirror averaging off, and asking for both is refused at once."""
    views = make_settings(bootstrap_training={"n_views": 4}).bootstrap_training
    assert views["mirror_average"] is False and views["n_views"] == 4
    # One group holds every view: its mirror is itself.
    assert make_settings(bootstrap_training={"n_views": 1}).bootstrap_training["mirror_average"]
    with pytest.raises(ValidationError, match="mirror_average needs a detector without views"):
        make_settings(bootstrap_training={"n_views": 4, "mirror_average": True})


def test_the_image_and_the_probes_must_go_together(make_settings):
    with pytest.raises(ValidationError, match="probes read depth or height channels"):
        make_settings(bootstrap_training={"image_kind": "bearing_angle", "probes": True})
    with pytest.raises(ValidationError, match="height channel .* is there for probes"):
        make_settings(
            bootstrap_training={"probes": False, "image_kind": "bearing_angle+depth+height"}
        )


@pytest.mark.parametrize("key", BOOLEAN_OPTIONS)
def test_switches_must_be_booleans(make_settings, key):
    with pytest.raises(ValidationError, match=f"{key} must be true or false, got 'false'"):
        make_settings(bootstrap_training={key: "false"})


def test_an_empty_scheduler_address_means_the_local_pool(monkeypatch):
    monkeypatch.setenv("SCANDET_DASK_SCHEDULER", " ")
    assert Settings().dask_scheduler is None
    monkeypatch.setenv("SCANDET_BOOTSTRAP_TRAINING", '{"n_rounds": 40}')
    assert Settings().bootstrap_training["n_rounds"] == 40
