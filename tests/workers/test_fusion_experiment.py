"""The ``fusion`` experiment (paper 001, Fig. 4) at its reduced size: series 1 only."""

import pytest


@pytest.mark.usefixtures("fusion_series1")
def test_fusion_experiment_reduced(run_experiment):
    report = run_experiment("fusion")
    assert set(report["results"]) == {"series1_recognition", "series1_generalization"}
    recognition = report["results"]["series1_recognition"]
    assert recognition["n_train"] + recognition["n_test"] <= 56
    for result in report["results"].values():
        assert set(result["descriptors"]) == {"sift", "hue", "surflet", "fusion"}
    # Shape alone tells apart cabinets, chairs and sofas seen from the trained views
    # (paper: "the 3D features alone are excellent at distinguishing objects")...
    assert recognition["descriptors"]["surflet"]["accuracy"] > 0.9
    # ... and fusion generalises to unseen views better than shape alone (its Sec. 4).
    generalization = report["results"]["series1_generalization"]["descriptors"]
    assert generalization["fusion"]["accuracy"] > generalization["surflet"]["accuracy"]
