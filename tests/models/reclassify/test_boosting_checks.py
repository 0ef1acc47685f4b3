"""scikit-learn's estimator checks for RUSSMOTEBoostClassifier, for each base learner."""

from __future__ import annotations

from sklearn.utils.estimator_checks import parametrize_with_checks

from models.reclassify.boosting import RUSSMOTEBoostClassifier

ESTIMATORS = [
    RUSSMOTEBoostClassifier(n_rounds=5, base="logistic", random_state=0),
    RUSSMOTEBoostClassifier(n_rounds=5, sampling="smote", base="linear_svm", random_state=0),
    RUSSMOTEBoostClassifier(n_rounds=5, sampling="rus", base="tree", random_state=0),
]


def expected_failed_checks(estimator) -> dict[str, str]:
    """None expected. The checks that do not apply to a binary-only classifier are the
    multiclass ones; with the ``multi_class = False`` tag (``__sklearn_tags__``)
    scikit-learn runs them on two-class data and adds a check that fitting three classes
    raises its "Only binary classification" error. ``xfail_strict`` makes a check listed
    here that passes a failure."""
    return {}


@parametrize_with_checks(
    ESTIMATORS, expected_failed_checks=expected_failed_checks, xfail_strict=True
)
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)
