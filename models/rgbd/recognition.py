"""Paper 001's recognition (Sec. 2.2): each object hypothesis of the depth segmentation
is described by a SIFT bag of words (texture), a hue bag of words (colour) and a
surflet-pair histogram (3-D shape); the chosen descriptors are concatenated and
classified by the rejecting K-50-N perceptron.

- :func:`describe` computes the raw descriptors of one hypothesis (the SIFT and hue
  descriptor sets and the surflet histogram), independent of any training.
- :func:`frame_examples` turns an annotated frame into training examples: the frame is
  segmented as at recognition time ("this database is segmented using the algorithm
  described in Sec. 2.1 to get cropped images and point clouds of the objects"), and
  each annotated object takes the hypothesis whose image box overlaps its LabelMe box
  best (IoU at least ``min_match_iou``); objects without one are reported, not used.
- :func:`fit_recognizer` learns the vocabularies (k-means on the training descriptors)
  and the perceptron; :class:`Recognizer` recognises the hypotheses of new frames and
  is stored as one .npz + JSON without pickle.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from models.dataset.labelme import AnnotatedObject, Annotation
from models.detection.artifact import (
    ArtifactError,
    prefixed,
    read_artifact,
    unprefixed,
    write_artifact,
)
from models.evaluation.boxes import iou_matrix
from models.rgbd.bag_of_words import (
    DEFAULT_WORDS,
    HUE_BINS,
    SIFT_DIMS,
    Vocabulary,
    hue_descriptors,
    sift_features,
)
from models.rgbd.frame import FrameError, RGBDFrame
from models.rgbd.fusion import RejectingMLPClassifier
from models.rgbd.segmentation import Hypothesis, Segmentation, SegmentationSettings, segment_frame
from models.rgbd.surflets import DEFAULT_BINS, DEFAULT_PAIRS, surflet_histogram

#: The descriptors, in the order their histograms are concatenated.
MODALITIES = ("sift", "hue", "surflet")
#: Modalities that read the colour image.
COLOUR_MODALITIES = ("sift", "hue")
#: Descriptor length of each bag-of-words modality.
DESCRIPTOR_DIMS = {"sift": SIFT_DIMS, "hue": HUE_BINS + 1}
FORMAT = "scandet.recognizer"
FORMAT_VERSION = 1


#: Ranges of the integer settings: the upper bounds keep a recognizer's work per
#: hypothesis bounded (a stored file is untrusted input).
_INTEGER_RANGES = {
    "n_words": (1, 10_000),
    "surflet_pairs": (1, 1_000_000),
    "surflet_bins": (1, 20),
    "hidden": (1, 10_000),
    "seed": (0, 2**32 - 1),
}


@dataclass(frozen=True)
class RecognitionSettings:
    """What a recognizer describes and how it is trained.

    ``modalities``: a non-empty subset of :data:`MODALITIES` (all three is the paper's
    fusion); ``n_words``: words per bag of words (the paper: 100); ``surflet_pairs``,
    ``surflet_bins``: pairs sampled per hypothesis and bins per surflet feature (the
    paper: 5, 625 cells); ``hidden``: hidden units (the paper: 50);
    ``rejection_threshold``: the top class probability must exceed it for a decision;
    ``min_match_iou``: a training object's box must overlap its hypothesis' box this
    much; ``seed``: k-means, the perceptron's initial weights and the surflet pairs.
    """

    modalities: tuple[str, ...] = MODALITIES
    n_words: int = DEFAULT_WORDS
    surflet_pairs: int = DEFAULT_PAIRS
    surflet_bins: int = DEFAULT_BINS
    hidden: int = 50
    rejection_threshold: float = 0.5
    min_match_iou: float = 0.5
    seed: int = 0

    def __post_init__(self):
        modalities = tuple(self.modalities)
        unknown = sorted(set(modalities) - set(MODALITIES))
        if not modalities or unknown or len(set(modalities)) != len(modalities):
            raise ValueError(
                f"modalities must be distinct names from {', '.join(MODALITIES)}, "
                f"got {', '.join(modalities) or 'none'}"
            )
        # Always in MODALITIES order, so the feature layout does not depend on spelling.
        object.__setattr__(self, "modalities", tuple(m for m in MODALITIES if m in modalities))
        for name, (low, high) in _INTEGER_RANGES.items():
            value = getattr(self, name)
            if not _is_int(value) or not low <= value <= high:
                raise ValueError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
        for name in ("rejection_threshold", "min_match_iou"):
            value = getattr(self, name)
            if not (_is_number(value) and 0.0 <= value <= 1.0):
                raise ValueError(f"{name} must be a number in [0, 1], got {value!r}")

    def to_json(self) -> dict:
        """The settings as a JSON object (``modalities`` a list)."""
        return {**asdict(self), "modalities": list(self.modalities)}


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _is_number(value) -> bool:
    return _is_int(value) or isinstance(value, (float, np.floating))


@dataclass(frozen=True, eq=False)
class Descriptors:
    """The raw descriptors of one hypothesis: ``sift`` (n, 128) uint8 (OpenCV's SIFT
    values are whole numbers 0-255), ``hue`` (m, 37) float32 local hue histograms,
    ``surflet`` (bins ** 4,) float64 histogram. Empty sets where a modality was not
    computed."""

    sift: np.ndarray
    hue: np.ndarray
    surflet: np.ndarray


@dataclass(frozen=True, eq=False)
class Example:
    """A training or test example: the frame's name, the annotated class, the hypothesis'
    descriptors."""

    name: str
    label: str
    descriptors: Descriptors


def describe(
    frame: RGBDFrame,
    segmentation: Segmentation,
    hypotheses: Sequence[Hypothesis],
    settings: RecognitionSettings,
    points: np.ndarray | None = None,
) -> list[Descriptors]:
    """The descriptors ``settings.modalities`` need of each of ``hypotheses`` (of
    ``segmentation`` of ``frame``); ``points``: the frame's organized cloud (H, W, 3),
    computed when not given. SIFT runs once on the frame, inside all the hypotheses'
    masks: a hypothesis gets the keypoints whose (refined, rounded) pixel is in its
    mask."""
    check_colour(frame, settings)
    n = len(hypotheses)
    sift = [np.zeros((0, DESCRIPTOR_DIMS["sift"]), np.uint8)] * n
    hue = [np.zeros((0, DESCRIPTOR_DIMS["hue"]), np.float32)] * n
    surflet = [np.zeros(0)] * n
    if "sift" in settings.modalities and n:
        owner = np.full(frame.depth_m.shape, -1, np.int64)
        for index, hypothesis in enumerate(hypotheses):
            owner[hypothesis.mask] = index
        positions, descriptors = sift_features(frame.color, owner >= 0)
        whose = owner[positions[:, 0], positions[:, 1]]
        # OpenCV's values are whole numbers 0-255: uint8 keeps them exactly.
        descriptors = np.clip(np.rint(descriptors), 0, 255).astype(np.uint8)
        sift = [descriptors[whose == index] for index in range(n)]
    if "hue" in settings.modalities:
        hue = [hue_descriptors(frame.color, h.mask) for h in hypotheses]
    if "surflet" in settings.modalities:
        points = frame.points() if points is None else points
        surflet = []
        for hypothesis in hypotheses:
            histogram = surflet_histogram(
                *hypothesis_surface(points, segmentation, hypothesis),
                n_pairs=settings.surflet_pairs,
                bins=settings.surflet_bins,
                rng=settings.seed,
            )
            surflet.append(histogram)
    return [Descriptors(*parts) for parts in zip(sift, hue, surflet, strict=True)]


def hypothesis_surface(
    points: np.ndarray, segmentation: Segmentation, hypothesis: Hypothesis
) -> tuple[np.ndarray, np.ndarray]:
    """The hypothesis' points (n, 3), metres, and their unit normals (n, 3), camera
    frame: the mask's pixels that have a normal (``points``: the organized cloud)."""
    normals = segmentation.normals[hypothesis.mask]
    defined = np.isfinite(normals).all(axis=1)
    return points[hypothesis.mask][defined], normals[defined]


def mask_box(mask: np.ndarray) -> tuple[int, int, int, int]:
    """``[x0, y0, x1, y1]`` pixel edges of a non-empty (H, W) mask."""
    rows, cols = np.nonzero(mask)
    return int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1


def frame_examples(
    name: str,
    frame: RGBDFrame,
    annotation: Annotation,
    settings: RecognitionSettings,
    segmentation: SegmentationSettings | None = None,
) -> tuple[list[Example], list[str]]:
    """The examples of one annotated frame (segmented, then matched by
    :func:`match_objects`) and the objects left out (``"NAME: label"`` with the reason).
    The frame needs its pose (the segmentation's floor)."""
    check_colour(frame, settings)
    if (annotation.image_height, annotation.image_width) != frame.depth_m.shape:
        raise FrameError(
            f"{name}: the annotation is for {annotation.image_width}x{annotation.image_height}"
            f" images, the frame is {frame.depth_m.shape[1]}x{frame.depth_m.shape[0]}"
        )
    points = frame.points()
    segmented = segment_frame(points, frame.floor_plane(), segmentation)
    matched, left_out = match_objects(
        name, annotation, segmented.hypotheses, settings.min_match_iou
    )
    described = describe(frame, segmented, [h for _, h in matched], settings, points)
    examples = [Example(name, obj.label, d) for (obj, _), d in zip(matched, described, strict=True)]
    return examples, left_out


def match_objects(
    name: str, annotation: Annotation, hypotheses: Sequence[Hypothesis], min_match_iou: float
) -> tuple[list[tuple[AnnotatedObject, Hypothesis]], list[str]]:
    """Pair each annotated object of frame ``name`` with the hypothesis its box overlaps
    most, one object per hypothesis (best overlaps first), if their box IoU is positive
    and at least ``min_match_iou``: two objects merged into one segment give one pair,
    not the same segment under two labels. Returns the pairs in annotation order and the
    objects left out, with the reason."""
    boxes = [mask_box(h.mask) for h in hypotheses]
    overlaps = iou_matrix(
        np.array([obj.box for obj in annotation.objects]).reshape(-1, 4),
        np.array(boxes, np.float64).reshape(-1, 4),
    )
    matched: dict[int, int] = {}  # object -> hypothesis
    for obj, hypothesis in sorted(np.ndindex(overlaps.shape), key=lambda pair: -overlaps[pair]):
        good = overlaps[obj, hypothesis] > 0 and overlaps[obj, hypothesis] >= min_match_iou
        if good and obj not in matched and hypothesis not in matched.values():
            matched[obj] = hypothesis
    pairs, left_out = [], []
    for index, obj in enumerate(annotation.objects):
        if index in matched:
            pairs.append((obj, hypotheses[matched[index]]))
            continue
        best = overlaps[index].max() if boxes else None
        if best is None:
            found = "no hypothesis"
        elif best > 0 and best >= min_match_iou:
            found = f"its best segment, IoU {best:.2f}, went to another object"
        else:
            found = f"best IoU {best:.2f}"
        left_out.append(f"{name}: {obj.label} not segmented ({found})")
    return pairs, left_out


def check_colour(frame: RGBDFrame, settings: RecognitionSettings) -> None:
    """:class:`FrameError` when ``settings`` describe colour and ``frame`` has none."""
    needs_colour = [m for m in settings.modalities if m in COLOUR_MODALITIES]
    if needs_colour and frame.color is None:
        raise FrameError(f"the frame has no colour image, which {', '.join(needs_colour)} need")


@dataclass(eq=False)
class Recognizer:
    """A trained recognizer: its settings, the vocabularies of its bag-of-words
    modalities, the perceptron, the segmentation it runs and what it was trained on."""

    settings: RecognitionSettings
    vocabularies: dict[str, Vocabulary]
    classifier: RejectingMLPClassifier
    segmentation: SegmentationSettings = field(default_factory=SegmentationSettings)
    training: dict = field(default_factory=dict)

    @property
    def classes(self) -> list[str]:
        return [str(c) for c in self.classifier.classes_]

    def features(self, descriptors: Sequence[Descriptors]) -> np.ndarray:
        """The classifier's input (n, K): the histograms of ``settings.modalities``
        concatenated in :data:`MODALITIES` order."""
        return feature_matrix(descriptors, self.vocabularies, self.settings.modalities)

    def recognize(
        self,
        frame: RGBDFrame,
        threshold: float | None = None,
        floor_plane: np.ndarray | None = None,
    ) -> dict:
        """Segment ``frame`` and classify each hypothesis. A JSON-ready dict:
        ``{"hypotheses": [{"mask", "box3d", "n_points", "box", "label", "score",
        "probabilities"}], "rejection_threshold", "floor_plane", "timings_ms"}``;
        ``label`` is None where the top probability ``score`` does not exceed the
        rejection threshold (``threshold``, default the recognizer's). ``floor_plane``
        ``(a, b, c, d)`` replaces the one the frame's pose implies (a supporting plane
        known otherwise, e.g. a table)."""
        check_colour(frame, self.settings)
        start = time.perf_counter()
        points = frame.points()
        plane = frame.floor_plane() if floor_plane is None else floor_plane
        segmentation = segment_frame(points, plane, self.segmentation)
        segmented = time.perf_counter()
        hypotheses = segmentation.hypotheses
        descriptors = describe(frame, segmentation, hypotheses, self.settings, points)
        described = time.perf_counter()
        results = []
        if threshold is None:
            threshold = self.settings.rejection_threshold
        if descriptors:
            X = self.features(descriptors)
            probabilities = self.classifier.predict_proba(X)
            labels, accepted = self.classifier.decide(X, threshold)
            decided = zip(hypotheses, probabilities, labels, accepted, strict=True)
            for h, p, label, ok in decided:
                results.append(
                    {
                        **h.to_json(),
                        "box": list(mask_box(h.mask)),
                        "label": str(label) if ok else None,
                        "score": float(p.max()),
                        "probabilities": dict(zip(self.classes, map(float, p), strict=True)),
                    }
                )
        end = time.perf_counter()
        return {
            "hypotheses": results,
            "rejection_threshold": float(threshold),
            "floor_plane": [float(v) for v in segmentation.floor_plane],
            "timings_ms": {
                "segmentation": round(1e3 * (segmented - start), 2),
                "descriptors": round(1e3 * (described - segmented), 2),
                "classification": round(1e3 * (end - described), 2),
                "total": round(1e3 * (end - start), 2),
            },
        }

    def save(self, path) -> str:
        """Write ``path`` (.npz) and its sidecar JSON; returns the archive's SHA-256."""
        arrays = prefixed(self.classifier.to_arrays(), "mlp")
        for name, vocabulary in self.vocabularies.items():
            arrays[f"vocabulary/{name}"] = vocabulary.centres
        metadata = {
            "image_kind": "rgbd",
            "classes": self.classes,
            "settings": self.settings.to_json(),
            "segmentation": asdict(self.segmentation),
            "training": self.training,
        }
        return write_artifact(path, arrays, metadata, format=FORMAT, version=FORMAT_VERSION)

    @classmethod
    def load(cls, path) -> Recognizer:
        """Read a recognizer written by :meth:`save`; :class:`ArtifactError` names what
        is wrong with the file."""
        arrays, metadata = read_artifact(path, {FORMAT: (FORMAT_VERSION,)})
        try:
            raw = dict(metadata["settings"])
            settings = RecognitionSettings(**{**raw, "modalities": tuple(raw["modalities"])})
            segmentation = _segmentation_settings(metadata["segmentation"])
            centres = unprefixed(arrays, "vocabulary")
            vocabularies = {}
            for modality in settings.modalities:
                if modality in COLOUR_MODALITIES:
                    vocabularies[modality] = _vocabulary(centres, modality, settings.n_words)
            classifier = RejectingMLPClassifier.from_arrays(
                unprefixed(arrays, "mlp"),
                rejection_threshold=settings.rejection_threshold,
                random_state=settings.seed,
            )
            expected = feature_width(vocabularies, settings)
            if classifier.n_features_in_ != expected:
                raise ValueError(
                    f"the perceptron takes {classifier.n_features_in_} features, the "
                    f"descriptors give {expected}"
                )
        except (AttributeError, KeyError, TypeError, ValueError) as error:
            raise ArtifactError(f"{path}: not a valid recognizer ({error})") from None
        return cls(settings, vocabularies, classifier, segmentation, metadata.get("training", {}))


def _vocabulary(centres: dict[str, np.ndarray], modality: str, n_words: int) -> Vocabulary:
    """The stored vocabulary of ``modality``, checked: (n_words, dims) finite floats."""
    if modality not in centres:
        raise ValueError(f"no vocabulary for {modality}")
    words = centres[modality]
    shape = (n_words, DESCRIPTOR_DIMS[modality])
    if words.dtype.kind != "f" or words.shape != shape or not np.isfinite(words).all():
        raise ValueError(
            f"the {modality} vocabulary must be {shape} finite floats, got {words.shape} "
            f"{words.dtype}"
        )
    return Vocabulary(words)


def _segmentation_settings(raw: dict) -> SegmentationSettings:
    """Stored segmentation settings, each of its default's type."""
    defaults = SegmentationSettings()
    for name, value in raw.items():
        default = getattr(defaults, name)  # an unknown name raises AttributeError
        ok = _is_int(value) if isinstance(default, int) else _is_number(value)
        if not ok:
            raise ValueError(f"segmentation setting {name} must be a number, got {value!r}")
    return SegmentationSettings(**raw)


def feature_width(vocabularies: dict[str, Vocabulary], settings: RecognitionSettings) -> int:
    """K, the length of the concatenated histograms."""
    widths = {"surflet": settings.surflet_bins**4}
    widths.update({name: v.n_words for name, v in vocabularies.items()})
    return sum(widths[m] for m in settings.modalities)


def feature_matrix(
    descriptors: Sequence[Descriptors], vocabularies: dict[str, Vocabulary], modalities
) -> np.ndarray:
    """(n, K) concatenated histograms of ``modalities`` for each descriptor set."""
    rows = []
    for d in descriptors:
        parts = []
        for modality in modalities:
            if modality == "surflet":
                parts.append(d.surflet)
            else:
                parts.append(vocabularies[modality].histogram(getattr(d, modality)))
        rows.append(np.concatenate(parts))
    return np.asarray(rows, np.float64)


def fit_recognizer(
    examples: Sequence[Example],
    settings: RecognitionSettings | None = None,
    segmentation: SegmentationSettings | None = None,
    training: dict | None = None,
) -> Recognizer:
    """Learn the vocabularies from the examples' descriptors and fit the perceptron on
    their concatenated histograms. ``training``: what to record about the data."""
    settings = settings or RecognitionSettings()
    counts = Counter(e.label for e in examples)
    if len(counts) < 2:
        raise ValueError(
            f"training needs examples of at least two classes, got {dict(counts) or 'none'}"
        )
    vocabularies = {}
    for modality in settings.modalities:
        if modality in COLOUR_MODALITIES:
            stacked = np.concatenate([getattr(e.descriptors, modality) for e in examples])
            if len(stacked) < settings.n_words:
                raise ValueError(
                    f"the training objects have {len(stacked)} {modality} descriptors, "
                    f"fewer than the {settings.n_words} words of its vocabulary"
                )
            vocabularies[modality] = Vocabulary.fit(stacked, settings.n_words, settings.seed)
    X = feature_matrix([e.descriptors for e in examples], vocabularies, settings.modalities)
    classifier = RejectingMLPClassifier(
        hidden=settings.hidden,
        rejection_threshold=settings.rejection_threshold,
        random_state=settings.seed,
    ).fit(X, np.array([e.label for e in examples]))
    record = {"examples": dict(sorted(counts.items())), **(training or {})}
    return Recognizer(
        settings, vocabularies, classifier, segmentation or SegmentationSettings(), record
    )
