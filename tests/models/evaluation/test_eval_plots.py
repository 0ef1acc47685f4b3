"""PR and ROC plots write readable, deterministic PNG files."""

from __future__ import annotations

import cv2
import numpy as np

from models.evaluation.classification_metrics import mean_roc
from models.evaluation.detection_metrics import evaluate_detections
from models.evaluation.plots import plot_pr_curves, plot_roc_curves


def _report():
    images = [
        {
            "detections": [
                {"label": "chair", "view": 0, "score": 0.9, "box": [0, 0, 20, 20]},
                {"label": "chair", "view": 1, "score": 0.4, "box": [50, 50, 70, 70]},
                {"label": "sofa", "view": 0, "score": 0.7, "box": [30, 0, 80, 20]},
            ],
            "truth": [
                {"label": "chair", "view": 0, "box": [0, 0, 20, 20]},
                {"label": "sofa", "view": 0, "box": [30, 0, 80, 20]},
                {"label": "monitor", "view": 0, "box": [90, 0, 110, 20]},
            ],
        }
    ]
    return evaluate_detections(images, ["chair", "sofa", "monitor", "desk"], n_views=2)


def test_plot_pr_curves_writes_png(tmp_path):
    path = plot_pr_curves(_report(), tmp_path / "pr.png")
    img = cv2.imread(str(path))
    assert img is not None and img.ndim == 3 and img.shape[0] > 100
    again = plot_pr_curves(_report(), tmp_path / "pr2.png", views=True)
    assert cv2.imread(str(again)) is not None
    plot_pr_curves(_report(), tmp_path / "pr3.png")
    assert (tmp_path / "pr.png").read_bytes() == (tmp_path / "pr3.png").read_bytes()


def test_plot_roc_curves_writes_png(tmp_path, rng):
    y = np.r_[np.ones(20, int), np.zeros(40, int)]
    s = rng.normal(size=60) + y
    m = mean_roc([y, y], [s, s + 0.1 * rng.normal(size=60)])
    curves = {"shared": (m.fpr, m.tpr, m.auc), "no sharing": ([0, 0.5, 1], [0, 0.7, 1], None)}
    path = plot_roc_curves(curves, tmp_path / "sub" / "roc.png", xlim=(-0.02, 0.5))
    assert cv2.imread(str(path)) is not None
    plot_roc_curves(curves, tmp_path / "roc2.png", xlim=(-0.02, 0.5))
    assert path.read_bytes() == (tmp_path / "roc2.png").read_bytes()
    assert cv2.imread(str(plot_roc_curves({}, tmp_path / "empty.png"))) is not None
