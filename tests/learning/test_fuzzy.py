"""Fuzzy sets, fuzzified states and state weights (omniq.learning.fuzzy)."""

from __future__ import annotations

import numpy as np
import pytest

from omniq.learning.fuzzy import FuzzyPartition, crisp_grid, state_weights

R = 0.15
PARTITION = FuzzyPartition()


def test_worked_example_of_the_paper() -> None:
    # Section III: memberships 0.5, 0.3, 0.1 -> rates 1 : 0.6 : 0.2 -> w = 1/1.8, 0.6/1.8, 0.2/1.8.
    np.testing.assert_allclose(state_weights(np.array([0.5, 0.3, 0.1])), [1 / 1.8, 0.6 / 1.8, 0.2 / 1.8])


def test_state_weights_reject_an_empty_membership() -> None:
    with pytest.raises(ValueError):
        state_weights(np.zeros(16))


def test_default_partition_has_sixteen_states() -> None:
    assert (PARTITION.n_distance, PARTITION.n_angle, PARTITION.n_states) == (2, 8, 16)


def test_weights_are_a_partition_of_unity_with_at_most_four_active_states() -> None:
    rng = np.random.default_rng(0)
    distances = rng.uniform(0.0, 15 * R, 3000)
    angles = rng.uniform(-40 * np.pi, 40 * np.pi, 3000)  # far outside +-pi on purpose
    for distance, angle in zip(distances, angles):
        mu = PARTITION.memberships(distance, angle)
        w = PARTITION.weights(distance, angle)
        assert mu.shape == w.shape == (16,)
        assert np.all(mu >= 0.0)
        assert mu.sum() == pytest.approx(1.0)
        assert w.sum() == pytest.approx(1.0)
        assert np.count_nonzero(w) <= 4


@pytest.mark.parametrize(
    ("distance_in_r", "d1"),
    [(0, 1), (1, 1), (2, 1), (3, 0.75), (4, 0.5), (5, 0.25), (6, 0), (9, 0)],
)
def test_distance_sets(distance_in_r: float, d1: float) -> None:
    mu = PARTITION.distance_memberships(distance_in_r * R)
    np.testing.assert_allclose(mu, [d1, 1.0 - d1], atol=1e-12)


@pytest.mark.parametrize(
    ("angle", "expected_set"),
    [
        (0.0, 0),  # B1 ahead
        (np.pi / 2, 2),  # B3 left
        (np.pi, 4),  # B5 behind ...
        (-np.pi, 4),  # ... from either side
        (-np.pi / 2, 6),  # B7 right
        (2 * np.pi + np.pi / 2, 2),  # wrapped
        (-6 * np.pi - np.pi / 4, 7),  # wrapped, B8 at -45 deg
    ],
)
def test_angle_sets_peak_at_their_centres(angle: float, expected_set: int) -> None:
    mu = PARTITION.angle_memberships(angle)
    expected = np.zeros(8)
    expected[expected_set] = 1.0
    np.testing.assert_allclose(mu, expected, atol=1e-12)


def test_angle_sets_are_triangles_half_way_between_centres() -> None:
    # 22.5 deg lies half-way between B1 (0) and B2 (45 deg); -22.5 deg between B1 and B8.
    np.testing.assert_allclose(PARTITION.angle_memberships(np.pi / 8)[[0, 1]], [0.5, 0.5])
    np.testing.assert_allclose(PARTITION.angle_memberships(-np.pi / 8)[[0, 7]], [0.5, 0.5])
    # 11.25 deg: a quarter of the way from B1 to B2.
    np.testing.assert_allclose(PARTITION.angle_memberships(np.pi / 16)[[0, 1]], [0.75, 0.25])


def test_state_layout_follows_table_three() -> None:
    # index = distance_index * 8 + angle_index: near/left is S3, far/behind is S13.
    assert PARTITION.dominant_state(1 * R, np.pi / 2) == 2
    assert PARTITION.dominant_state(8 * R, np.pi) == 12
    assert PARTITION.dominant_state(1 * R, 0.0) == 0
    assert [PARTITION.state_name(i) for i in (0, 8, 15)] == ["S1", "S9", "S16"]


def test_product_memberships_of_a_known_point() -> None:
    # d = 5r: D1 0.25, D2 0.75; theta = 56.25 deg: B2 0.75, B3 0.25.
    mu = PARTITION.memberships(5 * R, 5 * np.pi / 16)
    expected = np.zeros(16)
    expected[[1, 2, 9, 10]] = [0.1875, 0.0625, 0.5625, 0.1875]
    np.testing.assert_allclose(mu, expected, atol=1e-12)


def test_dominant_state_ties_go_to_the_lowest_index() -> None:
    # d = 4r, theta = 22.5 deg: S1, S2, S9 and S10 all have membership 0.25.
    assert PARTITION.dominant_state(4 * R, np.pi / 8) == 0


@pytest.mark.parametrize(
    "partition",
    [PARTITION, crisp_grid(2, 8), crisp_grid(4, 16), crisp_grid(8, 32), crisp_grid(1, 4)],
)
def test_cell_centre_is_dominated_by_its_own_state(partition: FuzzyPartition) -> None:
    for state in range(partition.n_states):
        distance, angle = partition.cell_centre(state)
        assert 0.0 < distance < partition.max_distance * partition.robot_radius
        assert -np.pi < angle <= np.pi
        assert partition.dominant_state(distance, angle) == state


def test_default_cell_centres() -> None:
    assert PARTITION.cell_centre(0) == pytest.approx((2 * R, 0.0))  # D1 cell [0, 4r]
    assert PARTITION.cell_centre(14) == pytest.approx((7 * R, -np.pi / 2))  # D2 cell [4r, 10r]


def test_crisp_grid_is_a_finer_ruspini_partition() -> None:
    grid = crisp_grid(4, 16)
    assert grid.n_states == 64
    np.testing.assert_allclose(grid.distance_breakpoints, np.linspace(2.0, 9.0, 4))  # out to D_max
    rng = np.random.default_rng(1)
    for distance, angle in zip(rng.uniform(0, 12 * R, 500), rng.uniform(-10, 10, 500)):
        assert grid.distance_memberships(distance).sum() == pytest.approx(1.0)
        assert grid.angle_memberships(angle).sum() == pytest.approx(1.0)
        mu = grid.memberships(distance, angle)
        assert mu.sum() == pytest.approx(1.0)
        assert np.count_nonzero(mu) <= 4


def test_inner_distance_sets_are_triangles() -> None:
    grid = FuzzyPartition(distance_breakpoints=(2.0, 4.0, 8.0))
    np.testing.assert_allclose(grid.distance_memberships(4 * R), [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(grid.distance_memberships(3 * R), [0.5, 0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(grid.distance_memberships(7 * R), [0.0, 0.25, 0.75], atol=1e-12)


def test_a_single_distance_set_is_constant() -> None:
    grid = crisp_grid(1, 8)
    for distance in (0.0, 0.5, 3.0):
        np.testing.assert_array_equal(grid.distance_memberships(distance), [1.0])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"distance_breakpoints": (6.0, 2.0)},
        {"distance_breakpoints": ()},
        {"n_angle": 0},
        {"robot_radius": 0.0},
        {"max_distance": 5.0},
    ],
)
def test_invalid_partitions_are_rejected(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        FuzzyPartition(**kwargs)


def test_state_index_out_of_range_is_rejected() -> None:
    with pytest.raises(ValueError):
        PARTITION.state_name(16)
    with pytest.raises(ValueError):
        PARTITION.cell_centre(-1)


@pytest.mark.parametrize(
    "partition",
    [
        FuzzyPartition(),
        crisp_grid(4, 16),
        crisp_grid(8, 32),
        FuzzyPartition(distance_breakpoints=(2.0,)),
        FuzzyPartition(n_angle=1),
        FuzzyPartition(n_angle=2),
    ],
)
def test_dominant_state_is_the_argmax_of_the_full_product(partition: FuzzyPartition) -> None:
    rng = np.random.default_rng(0)
    r = partition.robot_radius
    distances = np.concatenate(
        [rng.uniform(0, 12 * r, 3000), np.array(partition.distance_breakpoints) * r, [0.0]]
    )
    steps = np.arange(-3 * partition.n_angle, 3 * partition.n_angle + 1) * (2 * np.pi / partition.n_angle)
    angles = np.concatenate(
        [rng.uniform(-10, 10, 3000), steps, steps / 2, [0.0, -0.0, -1e-20, np.pi, -np.pi]]
    )
    for distance in distances:
        for angle in rng.choice(angles, 30):
            full = int(np.argmax(partition.memberships(float(distance), float(angle))))
            assert partition.dominant_state(float(distance), float(angle)) == full
    for distance, angle in zip(rng.choice(distances, 500), rng.choice(angles, 500)):
        assert partition.dominant_state(distance, angle) == int(
            np.argmax(partition.memberships(distance, angle))
        )
