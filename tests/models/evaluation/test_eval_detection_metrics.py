"""Detection matching, PR curves and AP on hand-worked examples."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest

from models.evaluation.detection_metrics import (
    FP,
    IGNORED,
    TP,
    average_precision,
    evaluate_detections,
    match_detections,
    precision_recall,
)

A = [0, 0, 20, 20]
B = [30, 30, 50, 50]
C = [0, 0, 20, 20]
D = [10, 10, 40, 40]
E_SMALL = [0, 0, 5, 5]


def _det(box, score, label="chair", view=None):
    return {"label": label, "view": view, "score": score, "box": box}


def _truth(box, label="chair", view=None, **kw):
    return {"label": label, "view": view, "box": box, **kw}


def three_images():
    """Hand-worked scenario, class "chair", 4 non-ignored truths (A, B, C, D).

    image 1: truths A, B.   d1 0.9 on A -> TP; d2 0.8 on A again (IoU 361/439) -> FP (dup.)
    image 2: truth C.       d3 0.7 far from C -> FP; d4 0.6 on C -> TP
    image 3: truths D and E (5x5, ignored).
                            d5 0.5 on E -> ignored; d6 0.4 on D -> TP;
                            d7 0.3, 5x5, on nothing -> ignored (too small);
                            d8 0.2 far, 20x20 -> FP
    Ranked non-ignored sequence: TP FP FP TP TP FP
      precision 1/1 1/2 1/3 2/4 3/5 3/6,  recall 1/4 1/4 1/4 2/4 3/4 3/4
    All-point AP: interpolated precision is 1 on (0, 1/4], 3/5 on (1/4, 3/4], 0 beyond:
      AP = 1/4 * 1 + 2/4 * 3/5 = 11/20.
    11-point AP: t = 0, .1, .2 -> 1; t = .3 .. .7 (5 values) -> 3/5; t = .8, .9, 1 -> 0:
      AP = (3 + 5 * 3/5) / 11 = 6/11.
    """
    return [
        {
            "detections": [_det(A, 0.9), _det([1, 1, 21, 21], 0.8)],
            "truth": [_truth(A), _truth(B)],
        },
        {
            "detections": [_det([60, 60, 80, 80], 0.7), _det(C, 0.6)],
            "truth": [_truth(C)],
        },
        {
            "detections": [
                _det(E_SMALL, 0.5),
                _det(D, 0.4),
                _det([100, 100, 105, 105], 0.3),
                _det([50, 50, 70, 70], 0.2),
            ],
            "truth": [_truth(D), _truth(E_SMALL)],
        },
    ]


def _match_image(image, **kw):
    boxes = [d["box"] for d in image["detections"]]
    scores = [d["score"] for d in image["detections"]]
    return match_detections(boxes, scores, [t["box"] for t in image["truth"]], **kw)


def test_hand_worked_statuses():
    im1, im2, im3 = (_match_image(im) for im in three_images())
    assert im1.status.tolist() == [TP, FP] and im1.n_truth == 2
    assert im2.status.tolist() == [FP, TP] and im2.n_truth == 1
    assert im3.status.tolist() == [IGNORED, TP, IGNORED, FP]
    assert im3.n_truth == 1 and im3.n_ignored_truth == 1
    assert im3.matched.tolist() == [1, 0, -1, -1]


def test_hand_worked_pr_and_ap():
    results = [_match_image(im) for im in three_images()]
    precision, recall, thresholds = precision_recall(results)
    np.testing.assert_allclose(precision, [1, 1 / 2, 1 / 3, 2 / 4, 3 / 5, 3 / 6])
    np.testing.assert_allclose(recall, [1 / 4, 1 / 4, 1 / 4, 2 / 4, 3 / 4, 3 / 4])
    np.testing.assert_allclose(thresholds, [0.9, 0.8, 0.7, 0.6, 0.4, 0.2])
    assert average_precision(precision, recall) == pytest.approx(float(Fraction(11, 20)))
    assert average_precision(precision, recall, "11point") == pytest.approx(6 / 11)
    with pytest.raises(ValueError):
        average_precision(precision, recall, "bogus")


def test_report_of_hand_worked_scenario_is_json():
    report = evaluate_detections(three_images(), ["chair"])
    chair = report["classes"]["chair"]
    assert chair["ap"] == pytest.approx(0.55)
    assert report["map"] == pytest.approx(0.55)
    assert (chair["n_truth"], chair["n_tp"], chair["n_fp"], chair["n_ignored"]) == (4, 3, 3, 2)
    assert chair["n_ignored_truth"] == 1  # image 3's small chair
    assert chair["views"] == {}
    assert json.loads(json.dumps(report)) == report


def test_each_truth_matched_once():
    m = match_detections([[0, 0, 20, 20], [0, 0, 20, 21]], [0.5, 0.9], [[0, 0, 20, 20]])
    # the higher-scored one (index 1) takes the truth; the other is a duplicate -> FP
    assert m.status.tolist() == [FP, TP]
    p, r, _ = precision_recall([m])
    np.testing.assert_allclose(p, [1.0, 0.5])
    np.testing.assert_allclose(r, [1.0, 1.0])


def test_highest_iou_unmatched_truth_is_chosen():
    t1, t2 = [0, 0, 20, 20], [2, 0, 22, 20]
    # det 0 is exactly t2 (IoU 1 vs 360/440 with t1); det 1 then takes the free t1
    m = match_detections([t2, t1], [0.9, 0.8], [t1, t2])
    assert m.status.tolist() == [TP, TP]
    assert m.matched.tolist() == [1, 0]


def test_iou_threshold_is_strict():
    truth = [[0, 0, 20, 20]]
    assert match_detections([[0, 0, 20, 10]], [1.0], truth).status.tolist() == [FP]  # 0.5
    assert match_detections([[0, 0, 20, 11]], [1.0], truth).status.tolist() == [TP]  # 0.55


def test_small_objects_and_detections_are_not_penalised():
    small_truth = [[0, 0, 9, 30]]  # 9 px wide -> ignored
    m = match_detections([[0, 0, 9, 30], [50, 50, 80, 80]], [0.9, 0.8], small_truth)
    assert m.n_truth == 0
    assert m.status.tolist() == [IGNORED, FP]
    # a small detection on nothing is ignored; a 10x10 one on nothing is a FP
    m = match_detections([[0, 0, 10, 9], [0, 0, 10, 10]], [0.9, 0.8], np.zeros((0, 4)))
    assert m.status.tolist() == [IGNORED, FP]
    # a small detection that matches a normal truth is still a TP
    m = match_detections([[0, 0, 9, 10]], [0.9], [[0, 0, 10, 10]])
    assert m.status.tolist() == [TP]
    # min_size is configurable
    m = match_detections([[0, 0, 9, 30]], [0.9], small_truth, min_size=5)
    assert m.status.tolist() == [TP] and m.n_truth == 1


def test_ignored_truth_prefers_normal_match_and_difficult_flag():
    # detection overlaps an ignored (difficult) truth best, but also a normal one > 0.5
    truths = [[0, 0, 20, 20], [1, 0, 21, 20]]
    m = match_detections([[1, 0, 21, 20]], [0.9], truths, difficult=[False, True])
    assert m.status.tolist() == [TP] and m.matched.tolist() == [0]
    assert m.n_truth == 1 and m.n_ignored_truth == 1
    m = match_detections([[0, 0, 20, 20]] * 2, [0.9, 0.8], [[0, 0, 20, 20]], difficult=[True])
    assert m.status.tolist() == [IGNORED, IGNORED] and m.n_truth == 0


def test_per_class_separation():
    images = [
        {
            "detections": [
                _det([0, 0, 20, 20], 0.9, "monitor"),  # on the chair: FP for monitor
                _det([40, 40, 60, 60], 0.8, "monitor"),
            ],
            "truth": [_truth([0, 0, 20, 20], "chair"), _truth([40, 40, 60, 60], "monitor")],
        }
    ]
    report = evaluate_detections(images, ["chair", "monitor", "sofa"])
    chair, monitor, sofa = (report["classes"][c] for c in ("chair", "monitor", "sofa"))
    assert chair["n_truth"] == 1 and chair["ap"] == 0.0 and chair["precision"] == []
    assert (monitor["n_tp"], monitor["n_fp"]) == (1, 1)
    np.testing.assert_allclose(monitor["precision"], [0.0, 0.5])
    assert monitor["ap"] == pytest.approx(0.5)
    assert sofa["ap"] is None and sofa["n_truth"] == 0
    assert report["map"] == pytest.approx(0.25)  # sofa has no truth: left out of the mean


def test_per_view_requires_predicted_and_true_view():
    images = [
        {
            "detections": [
                _det([0, 0, 20, 20], 0.9, view=0),  # right box, right view
                _det([40, 0, 60, 20], 0.8, view=0),  # right box, wrong view
            ],
            "truth": [_truth([0, 0, 20, 20], view=0), _truth([40, 0, 60, 20], view=1)],
        }
    ]
    report = evaluate_detections(images, ["chair"], n_views=3)
    chair = report["classes"]["chair"]
    assert chair["ap"] == pytest.approx(1.0)  # both boxes found, view ignored
    v = chair["views"]
    assert set(v) == {"0", "1", "2"}
    assert (v["0"]["n_tp"], v["0"]["n_fp"], v["0"]["n_truth"]) == (1, 1, 1)
    assert v["0"]["ap"] == pytest.approx(1.0)  # the FP ranks below the only TP
    assert v["1"]["n_truth"] == 1 and v["1"]["ap"] == 0.0  # the view-1 chair was missed
    assert v["2"]["ap"] is None
    # without n_views, the views present in the truth are reported
    assert set(evaluate_detections(images, ["chair"])["classes"]["chair"]["views"]) == {"0", "1"}


def test_each_view_counts_its_own_ignored_truths():
    # One chair per view: view 1's difficult, view 2's small (under 10 px).
    truth = [
        _truth([0, 0, 20, 20], view=0),
        {**_truth([40, 0, 60, 20], view=1), "difficult": True},
        _truth([80, 0, 85, 5], view=2),
    ]
    chair = evaluate_detections([{"detections": [], "truth": truth}], ["chair"], n_views=3)
    chair = chair["classes"]["chair"]
    assert chair["n_ignored_truth"] == 2
    assert [chair["views"][v]["n_ignored_truth"] for v in "012"] == [0, 1, 1]
    assert [chair["views"][v]["n_truth"] for v in "012"] == [1, 0, 0]


def test_ties_enter_together_and_empty_inputs():
    m1 = match_detections([[0, 0, 20, 20]], [0.5], [[0, 0, 20, 20]])
    m2 = match_detections([[50, 50, 70, 70]], [0.5], np.zeros((0, 4)))
    for order in ([m1, m2], [m2, m1]):
        p, r, t = precision_recall(order)
        np.testing.assert_allclose(p, [0.5])
        np.testing.assert_allclose(r, [1.0])
        np.testing.assert_allclose(t, [0.5])
    p, r, t = precision_recall([])
    assert p.size == r.size == t.size == 0
    assert average_precision(p, r) == 0.0
    assert match_detections(np.zeros((0, 4)), [], np.zeros((0, 4))).status.size == 0


def test_random_perfect_detector_has_ap_one(rng):
    images = []
    for _ in range(5):
        xy = rng.integers(0, 200, size=(4, 2))
        boxes = np.hstack([xy, xy + rng.integers(10, 40, size=(4, 2))]).tolist()
        images.append(
            {
                "detections": [_det(b, float(rng.random())) for b in boxes],
                "truth": [_truth(b) for b in boxes],
            }
        )
    chair = evaluate_detections(images, ["chair"], method="11point")["classes"]["chair"]
    # each detection sits exactly on its truth (IoU 1 beats any other overlap), so all TP
    assert chair["ap"] == pytest.approx(1.0)
