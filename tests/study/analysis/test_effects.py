"""Main effects and interactions of a two-level factorial (omniq.study.analysis.effects): known answers
on synthetic per-seed scores whose cell means are exact, and an interval that holds its level."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from omniq.study.analysis import inference
from omniq.study.analysis.effects import Factor, coefficients, factorial_effects, welch_contrast

FACTORS = (Factor("states", 16, 256), Factor("actions", 6, 18), Factor("method", "crisp", "fuzzy"))
NOISE = np.array([-0.3, -0.1, 0.0, 0.1, 0.3])  # mean exactly 0: each cell's mean is its model value


def _scores(model) -> dict:
    return {
        cell: model(cell[0] == 256, cell[1] == 18, cell[2] == "fuzzy") + NOISE
        for cell in itertools.product((16, 256), (6, 18), ("crisp", "fuzzy"))
    }


def test_main_effects_and_interactions_have_their_known_values() -> None:
    # 1 + 2 s + 0.5 k + 1 s k: states 2.5 (2 under crisp, 3 under fuzzy), method 1.0, states x method 1
    scores = _scores(lambda s, a, k: 1 + 2 * s + 0.5 * k + 1.0 * s * k)
    effects = {e.name: e for e in factorial_effects(scores, FACTORS, "m")}
    assert list(effects)[:3] == ["states", "actions", "method"]
    assert set(effects) >= {"states x method", "actions x method", "states x actions x method"}
    expected = {"states": 2.5, "actions": 0.0, "method": 1.0, "states x method": 1.0, "actions x method": 0.0}
    for name, value in expected.items():
        assert effects[name].estimate == pytest.approx(value, abs=1e-12)
    assert effects["states"].excludes_zero and not effects["actions"].excludes_zero
    assert effects["states"].low < 2.5 < effects["states"].high and effects["states"].seeds == 40
    assert 0.9 <= effects["states"].coverage_at_n <= 0.97  # Welch on normal cells holds about 95 %


def test_two_cells_give_the_two_sample_welch_interval() -> None:
    x, y = np.array([1.0, 2.0, 4.0, 5.0, 9.0]), np.array([0.5, 1.0, 1.5, 1.2])
    c = np.array([1.0, -1.0])
    means = np.array([x.mean(), y.mean()])
    variances = np.array([x.var(ddof=1), y.var(ddof=1)])
    estimate, low, high, _ = welch_contrast(c, means, variances, np.array([5.0, 4.0]))
    assert (float(estimate), float(low), float(high)) == pytest.approx(inference.difference_bounds(x, y))


def test_coefficients_of_a_main_effect_and_an_interaction() -> None:
    cells = list(itertools.product((16, 256), (6, 18), ("crisp", "fuzzy")))
    main = coefficients(cells, FACTORS, (0,))
    assert set(main) == {-0.25, 0.25} and main.sum() == 0
    both = coefficients(cells, FACTORS, (0, 2))
    assert both[cells.index((256, 6, "fuzzy"))] == 0.5 and both[cells.index((256, 6, "crisp"))] == -0.5


def test_a_missing_cell_or_a_single_seed_is_refused() -> None:
    scores = _scores(lambda s, a, k: 1.0)
    del scores[(16, 6, "crisp")]
    with pytest.raises(ValueError, match="cell"):
        factorial_effects(scores, FACTORS, "m")
    scores[(16, 6, "crisp")] = [1.0, float("nan")]
    with pytest.raises(ValueError, match="1 scored seed"):
        factorial_effects(scores, FACTORS, "m")
