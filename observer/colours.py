"""The LED colour classifier: blue or green from a spot's mean (B, G), by logistic regression.

As in the paper: a linear binary classifier on the blue and green components of the observed
colour, learned during calibration (``swarm observer calibrate-colors``). Features are B / 255
and G / 255; p(blue) = sigmoid(w_b B + w_g G + bias). The default, when nothing was trained, is
"blue when B > G" (w = (12, -12), bias 0): right for LEDs whose blue and green are each the
dominant channel, whatever the exposure, because the boundary passes through black.

Training is Newton's method (iteratively reweighted least squares, damped) with a small ridge penalty,
so perfectly separable data gives a finite, well-placed boundary. Saved as YAML::

    model: logistic
    features: [B, G]
    weights: [w_b, w_g]
    bias: c
    samples: n
    accuracy: a
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
import yaml

from swarm.core.errors import ConfigError, FieldError
from swarm.core.fields import FINITE, at_least, convert, within

FloatArray = npt.NDArray[np.float64]
DEFAULT_WEIGHT = 12.0


@dataclass(frozen=True)
class ColourClassifier:
    """p(blue | B, G) = sigmoid(w_b * B/255 + w_g * G/255 + bias)."""

    w_b: float = DEFAULT_WEIGHT
    w_g: float = -DEFAULT_WEIGHT
    bias: float = 0.0
    samples: int = 0  # training samples (0: the default classifier)
    accuracy: float | None = None  # on the training samples

    def __post_init__(self) -> None:
        for name in ("w_b", "w_g", "bias"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                raise ConfigError(f"colour classifier: {name} must be a finite number, got {value!r}")
        if self.w_b == 0.0 and self.w_g == 0.0:
            raise ConfigError("colour classifier: weights are both zero (it cannot tell blue from green)")

    def score(self, bgr: npt.ArrayLike) -> FloatArray:
        """The logit (> 0: blue) of each colour (N, 3) in BGR order, 0..255."""
        c = np.asarray(bgr, dtype=np.float64).reshape(-1, 3)
        return np.asarray((self.w_b / 255.0) * c[:, 0] + (self.w_g / 255.0) * c[:, 1] + self.bias)

    def p_blue(self, bgr: npt.ArrayLike) -> FloatArray:
        return np.asarray(1.0 / (1.0 + np.exp(-np.clip(self.score(bgr), -50, 50))))

    def classify(self, bgr: npt.ArrayLike) -> npt.NDArray[np.int8]:
        """+1 (blue) or -1 (green) for each colour (N, 3) BGR."""
        return np.where(self.score(bgr) > 0.0, 1, -1).astype(np.int8)

    @property
    def is_default(self) -> bool:
        return self.samples == 0


def fit_colour_classifier(bgr: npt.ArrayLike, is_blue: npt.ArrayLike, *, ridge: float = 1e-3,
                          iterations: int = 30) -> ColourClassifier:
    """Logistic regression of blue (True) / green (False) on (B, G) of colours (N, 3) BGR.

    Damped Newton (IRLS) steps until the penalised log-loss stops falling; ``ridge`` penalises
    the weights (and a tenth of it the bias). ConfigError when there are no samples of one of the colours.
    """
    c = np.asarray(bgr, dtype=np.float64).reshape(-1, 3)
    y = np.asarray(is_blue, dtype=bool).reshape(-1)
    if len(c) != len(y):
        raise ConfigError(f"colour training: {len(c)} colours but {len(y)} labels")
    n_blue = int(y.sum())
    if n_blue == 0 or n_blue == len(y):
        raise ConfigError(f"colour training needs samples of both colours (blue {n_blue}, green {len(y) - n_blue})")
    X = np.column_stack([c[:, 0] / 255.0, c[:, 1] / 255.0, np.ones(len(c))])
    t = y.astype(np.float64)
    penalty = np.diag([ridge, ridge, 0.1 * ridge]) * len(c)  # the bias too: separable data stays finite

    def loss(b: FloatArray) -> float:
        z = X @ b
        return float(np.sum(np.logaddexp(0.0, z) - t * z) + 0.5 * b @ penalty @ b)

    beta = np.array([DEFAULT_WEIGHT, -DEFAULT_WEIGHT, 0.0])  # start from the default: already close
    current = loss(beta)
    for _ in range(iterations):
        p = 1.0 / (1.0 + np.exp(-np.clip(X @ beta, -30, 30)))
        w = np.maximum(p * (1.0 - p), 1e-9)
        grad = X.T @ (p - t) + penalty @ beta
        hess = (X * w[:, None]).T @ X + penalty + 1e-9 * np.eye(3)
        step = np.linalg.solve(hess, grad)
        scale = 1.0
        while scale > 1e-4:  # damped Newton: halve the step until the loss goes down
            trial = beta - scale * step
            value = loss(trial)
            if value <= current:
                break
            scale *= 0.5
        else:
            break
        beta, change, current = trial, current - value, value
        if change < 1e-10 * max(1.0, abs(current)):
            break
    model = ColourClassifier(w_b=float(beta[0]), w_g=float(beta[1]), bias=float(beta[2]), samples=len(c))
    accuracy = float(np.mean((model.classify(c) > 0) == y))
    return ColourClassifier(w_b=model.w_b, w_g=model.w_g, bias=model.bias, samples=len(c), accuracy=accuracy)


def dump_colours(model: ColourClassifier) -> str:
    doc: dict[str, Any] = {"model": "logistic", "features": ["B", "G"], "weights": [model.w_b, model.w_g],
                           "bias": model.bias, "samples": model.samples}
    if model.accuracy is not None:
        doc["accuracy"] = round(model.accuracy, 6)
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def save_colours(path: str | Path, model: ColourClassifier) -> None:
    path = Path(path)
    try:
        path.write_text(dump_colours(model))
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write colour file ({exc.strerror})") from None


@dataclass(frozen=True)
class ColourFile:
    """A colour classifier file's fields (the module's docstring)."""

    model: Literal["logistic"]
    weights: tuple[Annotated[float, FINITE], Annotated[float, FINITE]]
    bias: Annotated[float, FINITE] = 0.0
    features: tuple[Literal["B"], Literal["G"]] = ("B", "G")
    samples: Annotated[int, at_least(0, "training samples")] = 0
    accuracy: Annotated[float, within(0.0, 1.0, "on the training samples")] | None = None


def load_colours(path: str | Path) -> ColourClassifier:
    """Read a colour classifier file (YAML, or the same map as JSON); ConfigError naming the file and field."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())  # JSON is YAML
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read colour file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML or JSON ({str(exc).splitlines()[0]})") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: a colour file is a map with model: logistic, weights: [w_b, w_g], bias: c")
    try:
        read: ColourFile = convert(doc, ColourFile)
        return ColourClassifier(w_b=read.weights[0], w_g=read.weights[1], bias=read.bias, samples=read.samples,
                                accuracy=read.accuracy)
    except FieldError as exc:
        raise ConfigError(exc.problem.message(str(path))) from None
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
