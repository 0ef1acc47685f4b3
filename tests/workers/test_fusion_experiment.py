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
        for descriptor in result["descriptors"].values():
            curves = descriptor["curves"]
            assert curves["rejection_ratio"] == sorted(curves["rejection_ratio"])  # monotone
            # At threshold 0 every decision is taken: the recognition ratio is the accuracy.
            assert curves["recognition_ratio"][0] == pytest.approx(descriptor["accuracy"])
    # Shape alone tells apart cabinets, chairs and sofas seen from the trained views.
    assert recognition["descriptors"]["surflet"]["accuracy"] > 0.7
