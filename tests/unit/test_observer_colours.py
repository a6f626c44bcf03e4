"""observer.colours: logistic regression on (B, G), its default, robustness to gain, its file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from observer.colours import ColourClassifier, fit_colour_classifier, load_colours, save_colours
from swarm.core.errors import ConfigError


def samples(rng: np.random.Generator, n: int, gains: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """LED spot colours (BGR) as a camera sees them: blue-ish and green-ish clusters, a random gain each."""
    blue = rng.normal([200, 140, 95], [12, 14, 10], (n, 3))
    green = rng.normal([105, 200, 125], [12, 12, 10], (n, 3))
    colours = np.vstack([blue, green]) * rng.uniform(*gains, (2 * n, 1))
    labels = np.r_[np.ones(n, bool), np.zeros(n, bool)]
    return np.clip(colours, 0, 255), labels


def test_trains_above_99_percent_and_survives_gain_changes() -> None:
    rng = np.random.default_rng(5)
    train, labels = samples(rng, 400, (0.8, 1.1))
    model = fit_colour_classifier(train, labels)
    assert model.accuracy is not None and model.accuracy > 0.99
    for gains in ((0.45, 0.55), (1.25, 1.4), (0.8, 1.1)):
        test, truth = samples(rng, 400, gains)
        assert np.mean((model.classify(test) > 0) == truth) > 0.99, gains
    p = model.p_blue(test)
    assert p[truth].mean() > 0.9 and p[~truth].mean() < 0.1


def test_separable_data_gives_a_finite_boundary_between_the_clusters() -> None:
    colours = np.array([[250, 100, 0], [240, 110, 0], [60, 250, 0], [70, 240, 0]], dtype=float)
    model = fit_colour_classifier(colours, [True, True, False, False])
    assert model.accuracy == 1.0
    assert np.isfinite([model.w_b, model.w_g, model.bias]).all()
    assert abs(model.w_b) < 1e3


def test_the_default_is_blue_when_b_exceeds_g() -> None:
    default = ColourClassifier()
    assert default.is_default
    assert list(default.classify([[200, 100, 50], [90, 210, 100], [20, 10, 5], [10, 20, 5]])) == [1, -1, 1, -1]


def test_file_round_trip_yaml_and_json(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    model = fit_colour_classifier(*samples(rng, 50, (0.9, 1.0)))
    path = tmp_path / "colours.yaml"
    save_colours(path, model)
    back = load_colours(path)
    assert back.w_b == pytest.approx(model.w_b) and back.bias == pytest.approx(model.bias)
    assert back.samples == 100
    js = tmp_path / "colours.json"
    js.write_text('{"model": "logistic", "weights": [10, -9], "bias": 0.5}')
    assert load_colours(js) == ColourClassifier(10.0, -9.0, 0.5)


@pytest.mark.parametrize(("text", "needle"), [
    ("model: svm\n", r"model: expected one of logistic, got 'svm'"),
    ("model: logistic\nweights: [1]\n", "weights: expected a list of 2 values"),
    ("model: logistic\nweights: [0, 0]\n", "both zero"),
    ("model: logistic\nweights: [1, 2]\nbias: x\n", "bias: expected a number, got 'x'"),
    ("model: logistic\nweights: [1, 2]\nfeatures: [R, G]\n", "features\\[0\\]: expected one of B, got 'R'"),
    ("model: [\n", "not valid"),
    ("model: logistic\nweights: [1, 2]\nsamples: -1\n", "samples: must be >= 0, got -1"),
    ("model: logistic\nweights: [1, .nan]\n", r"weights\[1\]: expected a finite number"),
    ("model: logistic\nweights: [1, 2]\ncolour: red\n", "colour: unknown field"),
])
def test_bad_files(tmp_path: Path, text: str, needle: str) -> None:
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=needle):
        load_colours(path)
    with pytest.raises(ConfigError, match="cannot read"):
        load_colours(tmp_path / "missing.yaml")


def test_training_needs_both_colours() -> None:
    with pytest.raises(ConfigError, match="both colours"):
        fit_colour_classifier([[200, 100, 0]] * 3, [True] * 3)
