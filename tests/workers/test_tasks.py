"""The service's training task hands its options on as ``scandet train`` takes them."""

from __future__ import annotations

import pytest

import workers.tasks
from workers.tasks import check_training_options, train_and_store


def test_a_training_hands_its_options_on(monkeypatch, tmp_path):
    """``reclassify`` and ``mirror_average`` become the second stage's options and a
    detection setting; the rest, ``mirror_scans`` among them, reach ``train_detector``."""
    seen = {}

    def training(dataset, out, **kwargs):
        seen.update(kwargs)
        raise RuntimeError("stopped after the call")

    monkeypatch.setattr(workers.tasks, "train_detector", training)
    options = {"mirror_scans": True, "mirror_average": True, "reclassify": {"n_rounds": 3}}
    check_training_options(options)
    with pytest.raises(RuntimeError, match="stopped"):
        train_and_store(tmp_path / "data", str(tmp_path), 7, options, None)
    assert seen["mirror_scans"] is True and seen["seed"] == 7
    assert seen["settings"].mirror_average is True and seen["reclassify"] == {"n_rounds": 3}
    assert list(tmp_path.iterdir()) == []  # the scratch file is not left behind
