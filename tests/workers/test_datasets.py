"""The experiments' dataset cache: generated once, reused, never half-written."""

from __future__ import annotations

import json

import pytest

from workers.experiments import datasets


def test_generates_once_then_reuses(tmp_path, monkeypatch):
    monkeypatch.setenv("SCANDET_CACHE_DIR", str(tmp_path))
    folder = datasets.ensure_preset("dut3d", seed=3, n_scenes=2, workers=1)
    manifest = json.loads((folder / "dataset.json").read_text())
    assert (manifest["preset"], manifest["seed"], manifest["samples"]) == ("dut3d", 3, 2)
    assert sorted(p.name for p in folder.glob("*.npz")) == ["scan0000.npz", "scan0001.npz"]
    stamp = (folder / "scan0000.npz").stat().st_mtime_ns
    assert datasets.ensure_preset("dut3d", seed=3, n_scenes=2, workers=1) == folder
    assert (folder / "scan0000.npz").stat().st_mtime_ns == stamp
    assert not folder.with_name(folder.name + ".partial").exists()


def test_incomplete_folder_is_regenerated(tmp_path, monkeypatch):
    monkeypatch.setenv("SCANDET_CACHE_DIR", str(tmp_path))
    folder = tmp_path / "datasets" / "dut3d-seed1-n1"
    folder.mkdir(parents=True)
    (folder / "dataset.json").write_text('{"preset": "dut3d", "seed": 1, "samples": 5}')
    assert datasets.ensure_preset("dut3d", seed=1, n_scenes=1, workers=1) == folder
    assert json.loads((folder / "dataset.json").read_text())["samples"] == 1


def test_unknown_preset_is_named():
    with pytest.raises(ValueError, match="unknown preset 'nope'"):
        datasets.ensure_preset("nope")


def test_a_flagged_dataset_has_a_folder_of_its_own(tmp_path, monkeypatch):
    monkeypatch.setenv("SCANDET_CACHE_DIR", str(tmp_path))
    plain = datasets.ensure_preset("dut3d", seed=3, n_scenes=2, workers=1)
    flagged = datasets.ensure_preset("dut3d", seed=3, n_scenes=2, workers=1, difficult=0.5)
    assert flagged.name == "dut3d-seed3-n2-difficult0.5" and plain.name == "dut3d-seed3-n2"
    assert json.loads((flagged / "dataset.json").read_text())["options"] == {"difficult": 0.5}
    # 0 flags nothing: the plain folder, not a copy of it.
    assert datasets.ensure_preset("dut3d", seed=3, n_scenes=2, workers=1, difficult=0) == plain
    with pytest.raises(ValueError, match="laser presets, not 'fusion'"):
        datasets.ensure_preset("fusion", n_scenes=1, difficult=0.5)
    with pytest.raises(ValueError, match=r"in \[0, 1\], got 2"):
        datasets.ensure_preset("dut3d", n_scenes=1, difficult=2)
