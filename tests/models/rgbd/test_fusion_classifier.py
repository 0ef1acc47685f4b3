"""The rejecting MLP: its forward pass against scikit-learn's, storage without pickle,
the rejection rule, and scikit-learn's estimator checks."""

import numpy as np
import pytest
from sklearn.datasets import make_classification
from sklearn.neural_network import MLPClassifier
from sklearn.preprocessing import StandardScaler
from sklearn.utils.estimator_checks import parametrize_with_checks

from models.rgbd.fusion import RejectingMLPClassifier


@pytest.mark.parametrize("n_classes", [2, 3, 5])
def test_probabilities_equal_scikit_learns_mlp(n_classes):
    X, y = make_classification(300, 20, n_informative=8, n_classes=n_classes, random_state=0)
    X[:, 3] *= 100.0  # scales differ, as bags of words and surflets do
    model = RejectingMLPClassifier(hidden=50, random_state=1).fit(X, y)
    scaler = StandardScaler().fit(X)
    reference = MLPClassifier(
        (50,), activation="logistic", solver="lbfgs", alpha=1e-3, max_iter=2000, random_state=1
    ).fit(scaler.transform(X), y)
    np.testing.assert_allclose(
        model.predict_proba(X), reference.predict_proba(scaler.transform(X)), atol=1e-10
    )
    np.testing.assert_array_equal(model.predict(X), reference.predict(scaler.transform(X)))


def test_arrays_round_trip_and_rejection():
    X, y = make_classification(200, 10, n_classes=3, n_informative=5, random_state=2)
    labels = np.array(["chair", "sofa", "cabinet"])[y]
    model = RejectingMLPClassifier(rejection_threshold=0.8).fit(X, labels)
    arrays = model.to_arrays()
    assert all(a.dtype != object for a in arrays.values())
    loaded = RejectingMLPClassifier.from_arrays(arrays, rejection_threshold=0.8)
    np.testing.assert_array_equal(loaded.predict_proba(X), model.predict_proba(X))
    top = model.predict_proba(X).max(axis=1)
    decided, accepted = loaded.decide(X)
    np.testing.assert_array_equal(decided, model.predict(X))
    np.testing.assert_array_equal(accepted, top > 0.8)
    assert loaded.decide(X, threshold=1.0)[1].sum() == 0
    assert loaded.decide(X, threshold=0.0)[1].all()


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda a: a.pop("output_bias"), "missing arrays output_bias"),
        (lambda a: a.update(mean=a["mean"][:-1]), "mean is \\(5,\\), expected \\(6,\\)"),
        (lambda a: a.update(hidden_bias=a["hidden_bias"][:3]), "hidden_bias is \\(3,\\)"),
        (lambda a: a.update(output_weights=a["output_weights"][:, :2]), "output_weights is"),
        (lambda a: a.update(hidden_weights=a["hidden_weights"][0]), "hidden_weights must be 2-D"),
        (lambda a: a.update(scale=np.zeros(6)), "scale must be positive"),
        (lambda a: a["output_weights"].__setitem__((0, 0), np.nan), "must be finite"),
        (lambda a: a.update(hidden_bias=a["hidden_bias"].astype(str)), "must be finite floating"),
        (lambda a: a.update(classes=np.array(["a", "a", "b"])), "classes must be distinct names"),
        (lambda a: a.update(classes=np.array(["a"])), "at least two classes"),
    ],
)
def test_from_arrays_refuses_arrays_that_do_not_fit(change, message):
    X, y = make_classification(100, 6, n_classes=3, n_informative=4, random_state=3)
    arrays = RejectingMLPClassifier().fit(X, y).to_arrays()
    change(arrays)
    with pytest.raises(ValueError, match=message):
        RejectingMLPClassifier.from_arrays(arrays)


def test_one_class_is_refused():
    with pytest.raises(ValueError, match="at least two classes"):
        RejectingMLPClassifier().fit(np.zeros((5, 2)), np.zeros(5))


@parametrize_with_checks([RejectingMLPClassifier(max_iter=200)])
def test_scikit_learn_estimator_checks(estimator, check):
    check(estimator)
