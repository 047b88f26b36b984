"""The learners (omniq.learning.agents): action selection, blending and the three update rules."""

from __future__ import annotations

import numpy as np
import pytest

from omniq.learning.agents import (
    ACTION_NAMES,
    ACTIONS,
    GOAL_STATE,
    Agent,
    Blend,
    ConventionalQ,
    FuzzyQLearning,
    FuzzyWeightedQ,
    QLearningConfig,
    blend_actions,
    greedy_table,
    make_agent,
)
from omniq.learning.fuzzy import FuzzyPartition

R = 0.15
FWD, BWD, LEFT, RIGHT, CW, CCW = range(6)
PARTITION = FuzzyPartition()

# A point active in four states (see test_fuzzy): d = 5r -> D1 0.25, D2 0.75;
# theta = 56.25 deg -> B2 0.75, B3 0.25. Weights: S2 0.1875, S3 0.0625, S10 0.5625, S11 0.1875.
MIXED = (5 * R, 5 * np.pi / 16)
S2, S3, S10, S11, S13 = 1, 2, 9, 10, 12
MIXED_WEIGHTS = {S2: 0.1875, S3: 0.0625, S10: 0.5625, S11: 0.1875}
FAR_BEHIND = PARTITION.cell_centre(S13)  # weight 1 on S13


def known_table() -> np.ndarray:
    """One clear greedy action per state around MIXED, and a goal row that must be ignored."""
    q = np.zeros((16, 6))
    q[GOAL_STATE] = 5.0  # never bootstrapped: the goal is worth 0
    q[S2, CW] = 0.4
    q[S3, LEFT] = 0.3
    q[S10, CCW] = 1.0
    q[S11, FWD] = 0.2
    q[S13, BWD] = 0.5
    return q


def agent_with_known_table(method: str, blend: str = "fixed-speed") -> Agent:
    agent = make_agent(method, blend=blend)
    agent.q[:] = known_table()
    return agent


# --- configuration and construction -------------------------------------------------------


def test_actions_follow_table_four() -> None:
    assert ACTION_NAMES == ("FWD", "BWD", "LEFT", "RIGHT", "CW", "CCW")
    np.testing.assert_array_equal(
        ACTIONS, [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, -1], [0, 0, 1]]
    )
    with pytest.raises(ValueError):
        ACTIONS[0, 0] = 2.0  # shared constant is read-only


def test_epsilon_schedule_decays_exponentially_to_its_floor() -> None:
    config = QLearningConfig()
    assert config.epsilon(0) == 1.0
    assert config.epsilon(10) == pytest.approx(0.99**10)
    assert config.epsilon(10_000) == 0.05


@pytest.mark.parametrize(
    ("method", "cls"),
    [("conventional", ConventionalQ), ("fuzzy", FuzzyWeightedQ), ("fql", FuzzyQLearning)],
)
def test_make_agent_builds_each_method(method: str, cls: type) -> None:
    agent = make_agent(method, blend="literal")
    assert isinstance(agent, cls)
    assert agent.method == method
    assert agent.q.shape == (16, 6) and agent.q.dtype == np.float64 and not agent.q.any()
    assert make_agent(method, partition=FuzzyPartition(n_angle=16)).q.shape == (32, 6)


def test_make_agent_rejects_unknown_names() -> None:
    with pytest.raises(ValueError, match="unknown method 'nope'"):
        make_agent("nope")
    with pytest.raises(ValueError, match="unknown blend 'nope'"):
        make_agent("fuzzy", blend="nope")


def test_greedy_table_names_the_goal_fin() -> None:
    table = greedy_table(known_table())
    assert len(table) == 16
    assert table[GOAL_STATE] == "FIN"
    assert [table[s] for s in (S2, S3, S10, S11, S13)] == ["CW", "LEFT", "CCW", "FWD", "BWD"]
    assert table[S13 + 1] == "FWD"  # an all-zero row: first action


# --- blending ------------------------------------------------------------------------------


def two_state_blend(a1: int, a2: int, blend: Blend, w1: float = 0.5) -> np.ndarray:
    weights = np.zeros(16)
    weights[[S2, S3]] = [w1, 1.0 - w1]
    actions = np.full(16, -1)
    actions[[S2, S3]] = [a1, a2]
    return blend_actions(weights, actions, blend)


def test_literal_blend_is_equation_two() -> None:
    np.testing.assert_allclose(two_state_blend(FWD, CCW, Blend.LITERAL), [0.5, 0.0, 0.5])
    np.testing.assert_allclose(two_state_blend(FWD, LEFT, Blend.LITERAL, 0.75), [0.75, 0.25, 0])


def test_fixed_speed_blend_has_the_length_of_one_action() -> None:
    half = np.sqrt(0.5)
    np.testing.assert_allclose(two_state_blend(FWD, CCW, Blend.FIXED_SPEED), [half, 0.0, half])
    # A diagonal moves exactly as fast as one conventional action, not faster.
    np.testing.assert_allclose(two_state_blend(FWD, LEFT, "fixed-speed", 0.75), [3, 1, 0] / np.sqrt(10))
    np.testing.assert_allclose(np.linalg.norm(two_state_blend(FWD, LEFT, "fixed-speed", 0.5)), 1.0)


def test_max_component_blend_puts_its_largest_component_at_full_speed() -> None:
    np.testing.assert_allclose(two_state_blend(FWD, CCW, Blend.MAX_COMPONENT), [1.0, 0.0, 1.0])
    np.testing.assert_allclose(two_state_blend(FWD, LEFT, "max-component", 0.75), [1, 1 / 3, 0])


@pytest.mark.parametrize("blend", list(Blend))
def test_opposite_actions_cancel_to_zero(blend: Blend) -> None:
    np.testing.assert_array_equal(two_state_blend(FWD, BWD, blend), np.zeros(3))
    # 0.1 + 0.2 - 0.3 is not exactly zero in floating point; it must not become full speed.
    weights = np.zeros(16)
    weights[[1, 2, 3]] = [0.1, 0.2, 0.3]
    actions = np.full(16, -1)
    actions[[1, 2, 3]] = [LEFT, LEFT, RIGHT]
    np.testing.assert_array_equal(blend_actions(weights, actions, blend), np.zeros(3))


def test_goal_state_contributes_the_zero_vector() -> None:
    weights = np.zeros(16)
    weights[[GOAL_STATE, S3]] = [0.5, 0.5]
    actions = np.full(16, -1)
    actions[[GOAL_STATE, S3]] = [FWD, LEFT]  # an action at the goal must be ignored
    np.testing.assert_allclose(blend_actions(weights, actions, Blend.LITERAL), [0.0, 0.5, 0.0])
    np.testing.assert_allclose(blend_actions(weights, actions, Blend.FIXED_SPEED), [0.0, 1.0, 0.0])


# --- decisions -----------------------------------------------------------------------------


def test_fuzzy_decision_blends_the_greedy_actions_of_all_active_states() -> None:
    decision = agent_with_known_table("fuzzy", blend="literal").greedy(*MIXED)
    assert decision.dominant_state == S10 and decision.dominant_action == CCW
    expected_actions = np.full(16, -1)
    expected_actions[[S2, S3, S10, S11]] = [CW, LEFT, CCW, FWD]
    np.testing.assert_array_equal(decision.state_actions, expected_actions)
    # 0.1875 CW + 0.0625 LEFT + 0.5625 CCW + 0.1875 FWD = (0.1875, 0.0625, 0.5625 - 0.1875).
    np.testing.assert_allclose(decision.command, [0.1875, 0.0625, 0.375])
    fixed = agent_with_known_table("fuzzy").greedy(*MIXED)
    literal = np.array([0.1875, 0.0625, 0.375])
    np.testing.assert_allclose(fixed.command, literal / np.linalg.norm(literal))
    peak = agent_with_known_table("fuzzy", blend="max-component").greedy(*MIXED)
    np.testing.assert_allclose(peak.command, [0.5, 1 / 6, 1.0])  # divided by 0.375


def test_conventional_command_is_always_one_action_row() -> None:
    agent = make_agent("conventional")
    rng = np.random.default_rng(3)
    agent.q[:] = rng.normal(size=agent.q.shape)
    for _ in range(300):
        distance, angle = rng.uniform(0, 12 * R), rng.uniform(-7, 7)
        decision = agent.act(distance, angle, 0.3, rng)
        if decision.dominant_state == GOAL_STATE:
            np.testing.assert_array_equal(decision.command, np.zeros(3))
            continue
        np.testing.assert_array_equal(decision.command, ACTIONS[decision.dominant_action])
        assert np.count_nonzero(decision.state_actions >= 0) == 1
        assert decision.weights[decision.dominant_state] == 1.0


def test_decision_arrays_are_read_only() -> None:
    decision = make_agent("fql").act(*MIXED, 0.5, np.random.default_rng(0))
    with pytest.raises(ValueError):
        decision.command[0] = 0.0
    with pytest.raises(ValueError):
        decision.state_actions[S10] = FWD


@pytest.mark.parametrize("method", ["conventional", "fuzzy", "fql"])
def test_ties_are_broken_at_random_in_act_and_by_first_index_in_greedy(method: str) -> None:
    agent = make_agent(method)  # all-zero table: every action ties
    rng = np.random.default_rng(0)
    chosen = {agent.act(*MIXED, 0.0, rng).dominant_action for _ in range(60)}
    assert len(chosen) > 3
    assert {agent.greedy(*MIXED).dominant_action for _ in range(5)} == {FWD}


@pytest.mark.parametrize("method", ["conventional", "fuzzy", "fql"])
def test_epsilon_controls_exploration_at_the_dominant_state(method: str) -> None:
    agent = agent_with_known_table(method)
    rng = np.random.default_rng(1)
    assert {agent.act(*MIXED, 0.0, rng).dominant_action for _ in range(50)} == {CCW}
    assert len({agent.act(*MIXED, 1.0, rng).dominant_action for _ in range(50)}) == 6


def test_fuzzy_agent_explores_only_at_the_dominant_state() -> None:
    rng = np.random.default_rng(2)
    fuzzy, fql = agent_with_known_table("fuzzy"), agent_with_known_table("fql")
    fuzzy_others = {int(fuzzy.act(*MIXED, 1.0, rng).state_actions[S2]) for _ in range(50)}
    fql_others = {int(fql.act(*MIXED, 1.0, rng).state_actions[S2]) for _ in range(50)}
    assert fuzzy_others == {CW}  # greedy, as in Table II
    assert len(fql_others) == 6  # FQL: every active state explores


@pytest.mark.parametrize("method", ["conventional", "fuzzy", "fql"])
def test_explore_among_others_never_draws_the_greedy_action(method: str) -> None:
    agent = make_agent(method, config=QLearningConfig(explore_among="others"))
    agent.q[:] = known_table()
    rng = np.random.default_rng(3)
    chosen = {agent.act(*MIXED, 1.0, rng).dominant_action for _ in range(200)}
    assert chosen == set(range(6)) - {CCW}  # every action but S10's greedy CCW
    assert {agent.act(*MIXED, 0.0, rng).dominant_action for _ in range(20)} == {CCW}


def test_explore_among_all_is_the_default_and_bad_values_are_refused() -> None:
    from omniq.errors import ConfigError

    assert QLearningConfig().explore_among == "all"
    with pytest.raises(ConfigError, match="explore_among"):
        QLearningConfig(explore_among="some")


@pytest.mark.parametrize("method", ["conventional", "fuzzy", "fql"])
def test_same_seed_gives_the_same_decisions(method: str) -> None:
    def run(seed: int) -> tuple[list[np.ndarray], np.ndarray]:
        agent, rng = make_agent(method), np.random.default_rng(seed)
        points = np.random.default_rng(99).uniform([0, -4], [12 * R, 4], size=(80, 2))
        trace = []
        for (distance, angle), (next_distance, next_angle) in zip(points[:-1], points[1:]):
            decision = agent.act(distance, angle, 0.3, rng)
            agent.update(decision, -distance, next_distance, next_angle, terminal=False)
            trace.append(np.concatenate([decision.state_actions, decision.command]))
        return trace, agent.q

    (trace_a, q_a), (trace_b, q_b), (trace_c, _) = run(5), run(5), run(6)
    np.testing.assert_array_equal(np.array(trace_a), np.array(trace_b))
    np.testing.assert_array_equal(q_a, q_b)
    assert not np.array_equal(np.array(trace_a), np.array(trace_c))


# --- updates, by hand (alpha 0.1, gamma 0.9) -----------------------------------------------


def conventional_decision() -> tuple[Agent, object]:
    agent = agent_with_known_table("conventional")
    decision = agent.greedy(*PARTITION.cell_centre(S10))  # crisp S10, greedy CCW (Q 1.0)
    assert (decision.dominant_state, decision.dominant_action) == (S10, CCW)
    return agent, decision


def test_conventional_update_by_hand() -> None:
    agent, decision = conventional_decision()
    # s' = S13, max Q(S13, .) = 0.5: target = -1 + 0.9 * 0.5 = -0.55; delta = -0.55 - 1.0 = -1.55;
    # Q(S10, CCW) = 1.0 + 0.1 * -1.55 = 0.845.
    td = agent.update(decision, -1.0, *FAR_BEHIND, terminal=False)
    assert td == pytest.approx(-1.55)
    expected = known_table()
    expected[S10, CCW] = 0.845
    np.testing.assert_allclose(agent.q, expected)


def test_conventional_terminal_update_does_not_bootstrap() -> None:
    agent, decision = conventional_decision()
    # target = r = -1; delta = -1 - 1.0 = -2; Q = 1.0 - 0.2 = 0.8.
    assert agent.update(decision, -1.0, *FAR_BEHIND, terminal=True) == pytest.approx(-2.0)
    assert agent.q[S10, CCW] == pytest.approx(0.8)


def test_next_goal_state_is_worth_zero() -> None:
    agent, decision = conventional_decision()
    # s' = S1 whose Q row holds 5.0 but counts as 0: delta = -1 + 0 - 1.0 = -2.
    td = agent.update(decision, -1.0, *PARTITION.cell_centre(GOAL_STATE), terminal=False)
    assert td == pytest.approx(-2.0)


def test_fuzzy_update_changes_only_the_dominant_entry() -> None:
    agent = agent_with_known_table("fuzzy")
    decision = agent.greedy(*MIXED)  # s_D = S10 (weight 0.5625), a_D = CCW
    # Same numbers as the conventional case: s'_D = S13, delta = -1 + 0.45 - 1.0 = -1.55,
    # Q(S10, CCW) = 0.845; S2, S3 and S11 were active too but keep their values.
    td = agent.update(decision, -1.0, *FAR_BEHIND, terminal=False)
    assert td == pytest.approx(-1.55)
    expected = known_table()
    expected[S10, CCW] = 0.845
    np.testing.assert_allclose(agent.q, expected)


def test_fuzzy_update_bootstraps_from_the_next_dominant_state() -> None:
    agent = agent_with_known_table("fuzzy")
    decision = agent.greedy(*MIXED)
    # x' = MIXED again: s'_D = S10 with max Q 1.0: delta = -1 + 0.9 - 1.0 = -1.1; Q = 0.89.
    assert agent.update(decision, -1.0, *MIXED, terminal=False) == pytest.approx(-1.1)
    assert agent.q[S10, CCW] == pytest.approx(0.89)


def test_fql_update_by_hand() -> None:
    agent = agent_with_known_table("fql")
    decision = agent.greedy(*MIXED)
    # Q(x) = 0.1875 * 0.4 + 0.0625 * 0.3 + 0.5625 * 1.0 + 0.1875 * 0.2 = 0.69375
    # V(x') = max Q(S13, .) = 0.5 (x' is S13 with weight 1)
    # delta = -1 + 0.9 * 0.5 - 0.69375 = -1.24375; each q[i, a_i] += 0.1 * delta * w_i:
    #   S2  CW   0.4 - 0.0233203125 = 0.3766796875
    #   S3  LEFT 0.3 - 0.0077734375 = 0.2922265625
    #   S10 CCW  1.0 - 0.0699609375 = 0.9300390625
    #   S11 FWD  0.2 - 0.0233203125 = 0.1766796875
    td = agent.update(decision, -1.0, *FAR_BEHIND, terminal=False)
    assert td == pytest.approx(-1.24375)
    expected = known_table()
    expected[S2, CW] = 0.3766796875
    expected[S3, LEFT] = 0.2922265625
    expected[S10, CCW] = 0.9300390625
    expected[S11, FWD] = 0.1766796875
    np.testing.assert_allclose(agent.q, expected)


def test_fql_updates_every_active_state_in_proportion_to_its_weight() -> None:
    agent = agent_with_known_table("fql")
    decision = agent.act(*MIXED, 0.5, np.random.default_rng(4))
    before = agent.q.copy()
    td = agent.update(decision, -0.3, *MIXED, terminal=True)
    change = agent.q - before
    assert np.count_nonzero(change) == 4
    for state, weight in MIXED_WEIGHTS.items():
        action = decision.state_actions[state]
        assert change[state, action] == pytest.approx(0.1 * td * weight)


def test_fql_bootstrap_gives_the_goal_state_zero_value() -> None:
    agent = agent_with_known_table("fql")
    decision = agent.greedy(*MIXED)
    # x' = d 3r, theta 0: S1 weight 0.75 (Q row 5.0, counts 0), S9 weight 0.25 (all zero):
    # V(x') = 0, delta = -1 - 0.69375 = -1.69375.
    assert agent.update(decision, -1.0, 3 * R, 0.0, terminal=False) == pytest.approx(-1.69375)
    assert agent.q[GOAL_STATE].tolist() == [5.0] * 6


@pytest.mark.parametrize("method", ["conventional", "fuzzy", "fql"])
def test_goal_state_is_never_updated(method: str) -> None:
    agent = agent_with_known_table(method)
    rng = np.random.default_rng(8)
    at_goal = agent.act(1 * R, 0.1, 0.5, rng)  # S1 dominant (and the only active near state)
    assert at_goal.dominant_state == GOAL_STATE and at_goal.dominant_action == -1
    assert at_goal.state_actions[GOAL_STATE] == -1
    for _ in range(20):
        distance, angle = rng.uniform(0, 8 * R), rng.uniform(-0.5, 0.5)
        agent.update(agent.act(distance, angle, 0.5, rng), -1.0, distance, angle, False)
    assert agent.q[GOAL_STATE].tolist() == [5.0] * 6


def test_act_rejects_an_invalid_epsilon() -> None:
    with pytest.raises(ValueError):
        make_agent("fuzzy").act(*MIXED, 1.5, np.random.default_rng(0))
