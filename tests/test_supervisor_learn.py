"""The learned isolation's forests: the shipped model loads, the numpy and the Python evaluation
agree, a supervisor file carries the model, bad model data is refused by name; training (with
scikit-learn) recovers a rule it was shown."""

from __future__ import annotations

import numpy as np
import pytest

from stages import CALIBRATED
from stages.supervisor import SupervisorConfig, load_supervisor, save_supervisor
from stages.supervisor.isolation import FEATURES
from stages.supervisor.learn import Forest, LearnError, shipped_forests


def test_shipped_forests_agree_row_by_row_with_the_scalar_walk() -> None:
    f = shipped_forests()
    assert f is not None and f.features == FEATURES
    rng = np.random.default_rng(3)
    X = rng.normal(0.0, 2.0, (300, len(FEATURES)))
    for forest in (f.no_current, f.current):
        rows = forest.predict_rows(X)
        one = np.array([forest.predict_one(list(x)) for x in X])
        np.testing.assert_array_equal(rows, one)
        assert set(np.unique(rows)) <= {1.0, 2.0, 3.0, 4.0, 5.0, 6.0}


def test_the_supervisor_file_carries_the_forests(tmp_path) -> None:  # type: ignore[no-untyped-def]
    cfg = SupervisorConfig.from_params(CALIBRATED, fitted=True, classifier=shipped_forests())
    back = load_supervisor(save_supervisor(cfg, tmp_path / "s.json"))
    assert back.classifier == cfg.classifier


def test_bad_forest_data_is_refused_by_name() -> None:
    good = Forest.from_arrays(feature=[0, -1, -1], threshold=[0.5, 0, 0], left=[1, -1, -1],
                              right=[2, -1, -1], value=[0, 1, 3], roots=[0]).to_dict()
    with pytest.raises(LearnError, match="forest field 'threshold'"):
        Forest.from_dict({**good, "threshold": ["x", 0, 0]})
    with pytest.raises(LearnError, match="different lengths or a root outside"):
        Forest.from_dict({**good, "roots": [5]})


def test_training_recovers_a_threshold_rule() -> None:
    pytest.importorskip("sklearn")
    from stages.supervisor.learn import train_forest
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (400, 3))
    y = np.where(X[:, 1] > 0.2, 1, 3)                 # class 1 above 0.2 on feature 1
    f = train_forest(X, y, trees=5, depth=4)
    T = rng.uniform(-1, 1, (200, 3))
    T = T[np.abs(T[:, 1] - 0.2) > 0.05]               # away from the boundary
    np.testing.assert_array_equal(f.predict_rows(T), np.where(T[:, 1] > 0.2, 1.0, 3.0))
