"""Walking styles from the step-to-foot ratio (Xiang et al. 2023 §2.3, Table 1) and their recognition accuracy."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from gaitmodels.errors import InsufficientDataError, InvalidParameterError

if TYPE_CHECKING:
    pass
from gaitmodels.models.rocker.equations import STYLES, WalkingStyle, _positive

# --- §2.3 walking styles and Table 1 ------------------------------------------------------------------------------


def classify_steps(step_length_m: npt.ArrayLike, foot_length_m: npt.ArrayLike) -> np.ndarray:
    """Walking style per step from ``r_s = S_l/f`` (Xiang §2.3 via SPEC_NOTES §2.3 item 4).

    ``r_s ≤ 1`` → "small_broken_steps" (the paper's ρ < 1); ``1 < r_s < 2`` → "inefficient" (ρ > 2);
    ``r_s ≥ 2`` → "inverted_pendulum" (1 < ρ ≤ 2; S_l = 2f exactly counts as inverted-pendulum walking).

    Returns
    -------
    array of str, the shape of the broadcast inputs. Raises InvalidParameterError for non-finite step lengths.
    """
    s = np.asarray(step_length_m, dtype=float)
    f = _positive(foot_length_m, "foot_length_m")
    if not np.all(np.isfinite(s)):
        raise InvalidParameterError("step lengths contain NaN or inf; drop the steps that could not be measured")
    r = s / f
    return np.select([r <= 1.0, r < 2.0], [STYLES[0], STYLES[1]], default=STYLES[2]).astype(str)


def style_shares(styles: Sequence[str] | np.ndarray) -> dict[WalkingStyle, float]:
    """Share (0–1) of each of the three styles among the given per-step labels (per trial)."""
    labels = np.asarray(styles, dtype=str)
    if labels.size == 0:
        raise InsufficientDataError("no steps to compute walking-style shares from")
    _check_labels(labels, "styles")
    return {s: float(np.mean(labels == s)) for s in STYLES}


def _check_labels(labels: np.ndarray, name: str) -> None:
    unknown = sorted(set(labels.tolist()) - set(STYLES))
    if unknown:
        raise InvalidParameterError(f"{name} contains unknown walking styles {unknown}; expected one of {STYLES}")


@dataclass(frozen=True)
class RecognitionResult:
    """Recognition accuracy and error rate per walking style (Xiang Table 1).

    Attributes
    ----------
    accuracy : style → share of the steps truly of that style that were labelled that style (NaN if none).
    error_rate : style → share of the steps truly of another style that were labelled this style (NaN if none).
    confusion : (3, 3) int array, rows = true style, columns = predicted style, in the order of ``STYLES``.
    n_true : style → number of steps truly of that style.
    """

    accuracy: Mapping[str, float]
    error_rate: Mapping[str, float]
    confusion: np.ndarray
    n_true: Mapping[str, int]

    def to_dict(self) -> dict[str, object]:
        return {"accuracy": dict(self.accuracy), "error_rate": dict(self.error_rate),
                "confusion": self.confusion.tolist(), "n_true": dict(self.n_true), "styles": list(STYLES)}


def recognition_accuracy(
    true_styles: Sequence[str] | np.ndarray, predicted_styles: Sequence[str] | np.ndarray
) -> RecognitionResult:
    """Per-style recognition accuracy and error rate over labelled steps (Xiang §3.3 and Table 1).

    Accuracy = correct / steps truly of the style; error rate = steps of other styles mistaken for this style / steps
    truly of other styles. With 100 steps per style this reading reproduces every row of Table 1 (e.g. subject 4: 99 %
    / 100 % / 96 % accuracy and an inefficient-walking error rate of 2.5 % = 5/200).
    """
    t = np.asarray(true_styles, dtype=str)
    p = np.asarray(predicted_styles, dtype=str)
    if t.shape != p.shape or t.ndim != 1:
        raise InvalidParameterError(
            f"true and predicted labels must be 1-D and equally long, got {t.shape} and {p.shape}"
        )
    _check_labels(t, "true_styles")
    _check_labels(p, "predicted_styles")
    confusion = np.array([[np.sum((t == a) & (p == b)) for b in STYLES] for a in STYLES], dtype=int)
    n_true = confusion.sum(axis=1)
    false_pos = confusion.sum(axis=0) - np.diag(confusion)
    n_other = n_true.sum() - n_true
    with np.errstate(invalid="ignore", divide="ignore"):
        acc = np.diag(confusion) / n_true
        err = false_pos / n_other
    return RecognitionResult(
        accuracy=dict(zip(STYLES, acc.tolist())),
        error_rate=dict(zip(STYLES, err.tolist())),
        confusion=confusion,
        n_true=dict(zip(STYLES, n_true.tolist())),
    )
