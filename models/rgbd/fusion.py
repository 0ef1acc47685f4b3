"""Paper 001's fusion classifier (Sec. 2.2): a K-50-N multilayer perceptron, sigmoid
hidden units, softmax outputs, biases in every layer, on the concatenated descriptors;
the decision is the most active output if it exceeds a rejection threshold, otherwise
no decision.

:class:`RejectingMLPClassifier` is a scikit-learn estimator. It standardises the
features (the bags of words and the 625 surflet cells differ in scale by two orders of
magnitude), fits scikit-learn's ``MLPClassifier`` (``activation="logistic"``; the paper
used PyBrain's backpropagation, we use L-BFGS, scikit-learn's choice for small sets),
and keeps its weights as plain arrays: prediction is the forward pass written out here,
so a stored classifier needs no pickle (:meth:`to_arrays` / :meth:`from_arrays`). With
two classes scikit-learn has one logistic output unit, which equals a two-unit softmax.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.neural_network import MLPClassifier
from sklearn.preprocessing import StandardScaler
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

#: The arrays of :meth:`RejectingMLPClassifier.to_arrays`, classes first.
_ARRAYS = (
    "classes",
    "mean",
    "scale",
    "hidden_weights",
    "hidden_bias",
    "output_weights",
    "output_bias",
)


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))  # = 1 / (1 + e^-z), without overflow


class RejectingMLPClassifier(ClassifierMixin, BaseEstimator):
    """K-``hidden``-N perceptron with a rejection threshold on its top probability.

    Parameters
    ----------
    hidden : int
        Hidden units (the paper: 50).
    rejection_threshold : float in [0, 1]
        :meth:`decide` accepts a sample when its top class probability exceeds it.
    alpha : float
        L2 penalty of the weights.
    max_iter : int
        L-BFGS iterations.
    random_state : int
        Seed of the initial weights.
    """

    def __init__(
        self, hidden=50, rejection_threshold=0.5, alpha=1e-3, max_iter=2000, random_state=0
    ):
        self.hidden = hidden
        self.rejection_threshold = rejection_threshold
        self.alpha = alpha
        self.max_iter = max_iter
        self.random_state = random_state

    # BLAS threads slow these small L-BFGS fits down (2.5-8x on 2 cores, as in
    # models.reclassify.boosting).
    @threadpool_limits.wrap(limits=1, user_api="blas")
    def fit(self, X, y):
        """``X`` (n_samples, n_features), ``y`` (n_samples,) labels, two classes or more.
        BLAS runs on one thread meanwhile."""
        X, y = validate_data(self, X, y)
        check_classification_targets(y)
        self.classes_ = np.unique(y)
        if len(self.classes_) < 2:
            raise ValueError(f"needs at least two classes, got one class {self.classes_.tolist()}")
        scaler = StandardScaler().fit(X)
        mlp = MLPClassifier(
            hidden_layer_sizes=(self.hidden,),
            activation="logistic",
            solver="lbfgs",
            alpha=self.alpha,
            max_iter=self.max_iter,
            random_state=self.random_state,
        )
        mlp.fit(scaler.transform(X), y)
        self.mean_, self.scale_ = scaler.mean_, scaler.scale_
        self.n_iter_ = mlp.n_iter_
        self.coefs_ = [c.copy() for c in mlp.coefs_]
        self.intercepts_ = [b.copy() for b in mlp.intercepts_]
        return self

    def predict_proba(self, X) -> np.ndarray:
        """Class probabilities (n_samples, n_classes), columns in ``classes_`` order."""
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        hidden = _sigmoid(((X - self.mean_) / self.scale_) @ self.coefs_[0] + self.intercepts_[0])
        output = hidden @ self.coefs_[1] + self.intercepts_[1]
        if output.shape[1] == 1:
            positive = _sigmoid(output[:, 0])
            return np.stack([1.0 - positive, positive], axis=1)
        output -= output.max(axis=1, keepdims=True)
        exp = np.exp(output)
        return exp / exp.sum(axis=1, keepdims=True)

    def predict(self, X) -> np.ndarray:
        """The most probable class of each sample (n_samples,), never rejecting."""
        check_is_fitted(self)
        return self.classes_[np.argmax(self.predict_proba(X), axis=1)]

    def decide(self, X, threshold: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(labels, accepted)``: :meth:`predict`'s labels and whether each top
        probability exceeds ``threshold`` (default ``rejection_threshold``)."""
        probabilities = self.predict_proba(X)
        threshold = self.rejection_threshold if threshold is None else threshold
        labels = self.classes_[np.argmax(probabilities, axis=1)]
        return labels, probabilities.max(axis=1) > threshold

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The fitted state as plain arrays (classes as unicode: a classifier read back
        by :meth:`from_arrays` predicts names)."""
        check_is_fitted(self)
        return {
            "classes": np.asarray(self.classes_).astype(str),
            "mean": self.mean_,
            "scale": self.scale_,
            "hidden_weights": self.coefs_[0],
            "hidden_bias": self.intercepts_[0],
            "output_weights": self.coefs_[1],
            "output_bias": self.intercepts_[1],
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], **params) -> RejectingMLPClassifier:
        """A fitted classifier from :meth:`to_arrays`' arrays; ``params`` as ``__init__``."""
        model = cls(**params)
        missing = sorted(set(_ARRAYS) - set(arrays))
        if missing:
            raise ValueError(f"missing arrays {', '.join(missing)}")
        classes = np.asarray(arrays["classes"])
        if classes.ndim != 1 or classes.dtype.kind != "U" or len(set(classes)) != len(classes):
            raise ValueError("classes must be distinct names")
        if len(classes) < 2:
            raise ValueError(f"needs at least two classes, got {classes.tolist()}")
        numbers = {}
        for name in _ARRAYS[1:]:
            value = np.asarray(arrays[name])
            if value.dtype.kind != "f" or not np.isfinite(value).all():
                raise ValueError(f"{name} must be finite floating-point numbers")
            numbers[name] = value.astype(np.float64)
        if numbers["hidden_weights"].ndim != 2:
            raise ValueError(f"hidden_weights must be 2-D, got {numbers['hidden_weights'].shape}")
        n_features, hidden = numbers["hidden_weights"].shape
        outputs = 1 if len(classes) == 2 else len(classes)
        expected = {
            "mean": (n_features,),
            "scale": (n_features,),
            "hidden_bias": (hidden,),
            "output_weights": (hidden, outputs),
            "output_bias": (outputs,),
        }
        for name, shape in expected.items():
            if numbers[name].shape != shape:
                raise ValueError(
                    f"{name} is {numbers[name].shape}, expected {shape} for {n_features} "
                    f"features, {hidden} hidden units and {len(classes)} classes"
                )
        if not (numbers["scale"] > 0).all():
            raise ValueError("scale must be positive")
        model.classes_ = classes.astype(str)
        model.mean_, model.scale_ = numbers["mean"], numbers["scale"]
        model.coefs_ = [numbers["hidden_weights"], numbers["output_weights"]]
        model.intercepts_ = [numbers["hidden_bias"], numbers["output_bias"]]
        model.n_features_in_ = n_features
        model.hidden = hidden
        return model
