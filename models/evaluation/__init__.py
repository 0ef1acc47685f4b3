"""Evaluation of detectors and classifiers, following Section III of paper 000.

* :mod:`.boxes` -- box area, IoU (element-wise and pairwise), greedy NMS.
* :mod:`.detection_metrics` -- per-image matching of detections to ground truth
  (IoU > 0.5, each truth matched once, objects/detections under 10x10 px not
  penalised), precision-recall curves, VOC average precision, per-class and
  per-view reports.
* :mod:`.classification_metrics` -- repeated stratified holdout (30 % train /
  70 % test, ten repeats), ROC curves, AUC, ROC averaged over repeats.
* :mod:`.plots` -- deterministic PNG figures of PR and ROC curves.

Boxes everywhere are ``[x0, y0, x1, y1]`` in pixel edges with exclusive ends, so
``[0, 0, 10, 10]`` covers 10 x 10 = 100 pixels.
"""
