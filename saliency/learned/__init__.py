"""The learned baselines: a per-point feature bank, a fitted model file and the ``learned`` method.

* ``_features``: the feature bank (geometric, pose and stacked maps), each
  column with its rotation invariance declared, and the feature-set texts;
* ``_model``: fitting scikit-learn's estimators on feature rows and the
  model file of plain arrays and JSON (no pickle);
* ``_estimator``: :class:`LearnedSaliency`, the method that predicts with a file.

Fitting over a dataset (which reads its ground truth) and cross-validation
live in the benchmark layer (:mod:`benchmarks.runs.fitting`,
:mod:`benchmarks.runs.cross_validation`).
"""

from saliency.learned._estimator import LearnedSaliency
from saliency.learned._features import (
    GEOMETRIC_COLUMNS,
    POSE_COLUMNS,
    FeatureColumn,
    FeatureSet,
    feature_matrix,
    feature_set_text,
    parse_feature_set,
)
from saliency.learned._features import GROUPS as FEATURE_GROUPS
from saliency.learned._model import (
    ESTIMATORS,
    TARGETS,
    LearnedModel,
    file_sha256,
    fit_model,
    pcsal_version,
    read_model,
    write_model,
)

__all__ = [
    "ESTIMATORS",
    "FEATURE_GROUPS",
    "GEOMETRIC_COLUMNS",
    "POSE_COLUMNS",
    "TARGETS",
    "FeatureColumn",
    "FeatureSet",
    "LearnedModel",
    "LearnedSaliency",
    "feature_matrix",
    "feature_set_text",
    "file_sha256",
    "fit_model",
    "parse_feature_set",
    "pcsal_version",
    "read_model",
    "write_model",
]
