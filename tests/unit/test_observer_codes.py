"""observer.codes: templates, circular cross-correlation and the paper's unique mapping above KeyCorrThr."""

from __future__ import annotations

import numpy as np
import pytest

from observer.codes import KeyTemplates, correlate, expected_colour, key_pattern, unique_mapping
from observer.keys import generate_keys

PAIRS = [k.pair for k in generate_keys(12)]
W = 40


def code_of(blue: int, green: int, phase: int, n: int = W) -> np.ndarray:
    """What a (blue, green) LED started at ``phase`` shows over n frames (oldest first)."""
    return np.array([expected_colour(blue, green, phase + f) for f in range(n)], dtype=np.int8)


def test_templates_hold_every_phase() -> None:
    t = KeyTemplates.build([(2, 3)], 10)
    assert t.matrix.shape == (5, 10)
    assert list(key_pattern(2, 3)) == [1, 1, -1, -1, -1]
    # row psi: the newest frame (last column) is at phase psi
    for row, psi in zip(t.matrix, t.phase_of_row):
        assert row[-1] == expected_colour(2, 3, int(psi))


def test_a_code_matches_its_own_key_at_the_right_phase() -> None:
    templates = KeyTemplates.build(PAIRS, W)
    for k, (b, g) in enumerate(PAIRS):
        start = 3 * k + 1
        ccm, phase = correlate(code_of(b, g, start)[None, :], templates)
        assert ccm[0, k] == pytest.approx(1.0)
        assert np.argmax(ccm[0]) == k
        assert phase[0, k] == (start + W - 1) % (b + g)  # the phase at the newest frame
        assert np.delete(ccm[0], k).max() < 0.85


def test_unseen_frames_do_not_count_and_a_steady_light_matches_nothing() -> None:
    templates = KeyTemplates.build(PAIRS, W)
    b, g = PAIRS[5]
    code = code_of(b, g, 0)
    code[::3] = 0  # a third of the frames missed
    ccm, _ = correlate(code[None, :], templates)
    assert ccm[0, 5] == pytest.approx(1.0)
    steady = np.full((2, W), -1, dtype=np.int8)
    steady[1] = 0
    ccm, _ = correlate(steady, templates)
    assert np.all(ccm == 0.0)
    with pytest.raises(ValueError, match="shape"):
        correlate(np.zeros((1, W + 1)), templates)


def test_a_code_matching_no_key_gets_no_mapping() -> None:
    rng = np.random.default_rng(2)
    templates = KeyTemplates.build(PAIRS, W)
    runs = np.repeat(np.resize([1, -1], 40), rng.integers(1, 5, 40))[:W]  # irregular blinking
    ccm, _ = correlate(runs[None, :], templates)
    assert ccm.max() < 0.9
    assert unique_mapping(ccm, 0.9) == []


def test_the_papers_example_mapping() -> None:
    ccm = np.array([[0.20, 0.60, 0.93, 0.10, 0.23],
                    [0.60, 0.85, 0.63, 0.37, 0.56],
                    [0.91, 0.60, 0.20, 0.94, 0.37],
                    [0.86, 0.46, 0.10, 0.97, 0.92]])
    assert sorted(unique_mapping(ccm, 0.9)) == [(0, 2), (2, 0), (3, 3)]
    assert unique_mapping(np.zeros((0, 3)), 0.9) == []


def test_one_to_one_when_two_codes_want_one_key() -> None:
    ccm = np.array([[0.95], [0.99]])
    assert unique_mapping(ccm, 0.9) == [(1, 0)]
