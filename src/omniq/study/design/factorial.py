"""The factorial resolution study (`omniq reproduce --variants factorial`, issue 36): states x actions x
method on one training distribution.

- states {16, 64, 256}: the 2 x 8, 4 x 16 and 8 x 32 grids (n_distance x n_angle, as the resolution
  set), each as the crisp grid (conventional Q-learning) and as the fuzzy partition (the paper's
  weighted actions);
- actions {6 (Table IV), 10, 18} (`omniq.learning.actions`; Table IV's six keep their indices first);
- tile coding at 6 actions as a reference;
- every one of these trains on the study's random-target episodes alone (`TrainingConfig.curriculum`
  False: one target per episode, `omniq.task.curriculum.random_target`), no per-cell curriculum, for the
  same budget of control steps;
- the paper's curriculum (then random targets up to the same budget) as variants of their own at 16
  states and 6 actions, both methods (`-curriculum`);
- a decaying learning rate (`QLearningConfig.alpha_decay`, `ALPHA_DECAY`) at 16 states and 6 actions,
  both methods (`-decay`): whether the single-checkpoint collapses are the constant rate's.

Checkpoints fall at log-spaced control steps (`CHECKPOINTS`, 500 to the budget) on validation sets
8-11 of the 16 shipped (`CHECKPOINT_OFFSET`): apart from the first four that `omniq tune` scores its
trials on by default.
"""

from __future__ import annotations

from dataclasses import replace

from omniq.study.design.study import StudyConfig, Variant

GRIDS = ((2, 8), (4, 16), (8, 32))  # n_distance x n_angle: 16, 64 and 256 states
ACTION_SETS = (6, 10, 18)
METHODS = (("crisp", "conventional"), ("fuzzy", "fuzzy"))  # (name, TrainingConfig.method)
ALPHA_DECAY = 1e-4  # update t learns at 0.1 / (1 + 1e-4 t): 0.05 at 10,000 updates, about 0.009 at 100,000
BUDGET_STEPS = 100_000  # control steps of every policy (the floor; see plan.json's cost)
CHECKPOINTS = (500, 1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000, 200_000, 500_000, 1_000_000)
CHECKPOINT_SETS = 4
CHECKPOINT_OFFSET = 8  # validation sets 8-11: tuning scores its trials on the first ones


def _name(method: str, n_distance: int, n_angle: int, actions: int) -> str:
    return f"{method}-{n_distance * n_angle}-{actions}a"


def _cells() -> tuple[Variant, ...]:
    return tuple(
        Variant(
            _name(name, nd, na, actions),
            method,
            n_distance=nd,
            n_angle=na,
            n_actions=actions,
            curriculum=False,
        )
        for name, method in METHODS
        for nd, na in GRIDS
        for actions in ACTION_SETS
    )


FACTORIAL: tuple[Variant, ...] = (
    *_cells(),
    Variant("tiles-6a", "tiles", curriculum=False),
    *(Variant(f"{name}-16-6a-curriculum", method) for name, method in METHODS),
    *(
        Variant(f"{name}-16-6a-decay", method, curriculum=False, alpha_decay=ALPHA_DECAY)
        for name, method in METHODS
    ),
)
"""Every variant of the factorial set, in the report's order."""


def checkpoints(budget: int) -> tuple[int, ...]:
    """The log-spaced checkpoints (1-2-5 steps from 500) below `budget`, and the budget itself."""
    return (*(at for at in CHECKPOINTS if at < budget), budget)


def factorial_config(
    base: StudyConfig, budget: int = BUDGET_STEPS, variants: tuple[Variant, ...] = FACTORIAL
) -> StudyConfig:
    """`base` running `variants` of the factorial set at `budget` control steps a policy, with the
    set's log-spaced checkpoints on its validation sets (no checkpoint_every)."""
    return replace(
        base,
        variants=variants,
        budget_steps=budget,
        checkpoint_every=None,
        checkpoint_at=checkpoints(budget),
        checkpoint_sets=CHECKPOINT_SETS,
        checkpoint_first_set=CHECKPOINT_OFFSET,
    )
