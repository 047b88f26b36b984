"""Train one policy per method with the paper's curriculum, evaluate each on the 4 test sets.

Everything that matters is set here, at the top. Run: python experiments/train_and_evaluate.py
"""

from dataclasses import replace

import numpy as np

from omniq.learning.agents import QLearningConfig
from omniq.learning.oracle import Oracle
from omniq.task.env import TaskConfig
from omniq.task.evaluation import evaluate, shipped_test_sets
from omniq.task.policy_table import policy_table
from omniq.task.trainer import train
from omniq.task.training import Policy, TrainingConfig

SEED = 0
METHODS = ("conventional", "fuzzy", "fql")
Q = QLearningConfig(
    learning_rate=0.1, discount=0.9, epsilon_start=1.0, epsilon_decay=0.99, epsilon_floor=0.05
)
TASK = TaskConfig(control_period=0.5, max_speed=0.5, max_yaw_rate=np.pi / 4, target_time_limit=20.0)
BASE = TrainingConfig(seed=SEED, q=Q, task=TASK, max_episodes=600, continuation_episodes=100)

# 1. Train: the curriculum (one state's target until reached, then the next), then random targets.
policies = []
for method in METHODS:
    result = train(replace(BASE, method=method))
    print(
        f"{method:12} {result.episodes} episodes ({result.sweeps} sweeps, converged {result.converged}), "
        f"{result.wall_time_s:.1f} s"
    )
    policies.append(Policy(result.config, result.q, {}))

# 2. The learned policies side by side, like the paper's Tables V and VI.
print(policy_table(policies))

# 3. Evaluate: targets one after another, elapsed time per test set; the oracle is the lower bound.
controllers = {p.config.method: p.agent() for p in policies} | {"oracle": Oracle()}
print(f"\n{'':12}" + "".join(f"{s.name:>14}" for s in shipped_test_sets()))
for name, controller in controllers.items():
    results = [evaluate(controller, test_set, task=TASK) for test_set in shipped_test_sets()]
    print(f"{name:12}" + "".join(f"{r.elapsed_s:9.1f} s {r.reached}/{r.targets}" for r in results))
