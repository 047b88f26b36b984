"""A first deep agent in one file, in the CleanRL manner: DQN on omniq/TargetReaching-v1.

The robot sees what the paper's learners see (the target's distance and bearing) and acts with
Table IV's six actions (`omniq.gym.DiscreteActions`); each episode is one target drawn around it,
terminated when reached. After training, the greedy policy runs the study's protocol through
`omniq.evaluate_policy`: the four test sets beside the oracle, the 16 generated sets and the 60 s
re-runs, and the script prints the study's scores.

    pip install -e ".[gym]" torch
    OMP_NUM_THREADS=1 python experiments/cleanrl_dqn.py --total-timesteps 30000 --seed 1

Every setting is a field of `Args` (``--total-timesteps``, ``--learning-rate``, ...). Only gymnasium,
torch, numpy, ``omniq.gym`` (the ids and the action wrapper) and ``omniq.evaluate_policy`` are used.
"""

from __future__ import annotations

import argparse
import dataclasses
import random
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from gymnasium.wrappers import FilterObservation, FlattenObservation

import omniq
import omniq.gym  # registers omniq/TargetReaching-v1


@dataclass
class Args:
    seed: int = 1
    """seed of the experiment (torch, numpy, the env's targets)"""
    env_id: str = "omniq/TargetReaching-v1"
    """the environment: one target per episode"""
    total_timesteps: int = 30_000
    """control steps (0.5 s each) of training"""
    learning_rate: float = 5e-4
    buffer_size: int = 30_000
    gamma: float = 0.9
    """the tabular learners' discount"""
    tau: float = 1.0
    """target network update rate (1: a hard copy)"""
    target_network_frequency: int = 500
    batch_size: int = 64
    start_e: float = 1.0
    end_e: float = 0.05
    """the tabular learners' exploration floor"""
    exploration_fraction: float = 0.3
    learning_starts: int = 1_000
    train_frequency: int = 4
    quick_eval: bool = False
    """evaluate on the four test sets only (no generated sets, no 60 s re-runs)"""


def make_env(env_id: str) -> gym.Env:
    """Distance and bearing as a Box(2) (sorted keys: target_angle, target_distance), Table IV's actions."""
    env = gym.make(env_id)
    env = FlattenObservation(FilterObservation(env, ["target_distance", "target_angle"]))
    return omniq.gym.DiscreteActions(env)


class QNetwork(nn.Module):
    def __init__(self, env: gym.Env) -> None:
        super().__init__()
        self.network = nn.Sequential(
            nn.Linear(int(np.prod(env.observation_space.shape)), 64),
            nn.ReLU(),
            nn.Linear(64, 64),
            nn.ReLU(),
            nn.Linear(64, env.action_space.n),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x)


def linear_schedule(start_e: float, end_e: float, duration: int, t: int) -> float:
    slope = (end_e - start_e) / duration
    return max(slope * t + start_e, end_e)


class ReplayBuffer:
    """Transitions in a ring; `terminated` (not truncated) ends the bootstrap."""

    def __init__(self, size: int, obs_dim: int) -> None:
        self.obs = np.zeros((size, obs_dim), np.float32)
        self.next_obs = np.zeros((size, obs_dim), np.float32)
        self.actions = np.zeros(size, np.int64)
        self.rewards = np.zeros(size, np.float32)
        self.dones = np.zeros(size, np.float32)
        self.size, self.pos, self.full = size, 0, False

    def add(self, obs, next_obs, action, reward, terminated) -> None:
        i = self.pos
        self.obs[i], self.next_obs[i], self.actions[i] = obs, next_obs, action
        self.rewards[i], self.dones[i] = reward, float(terminated)
        self.pos = (i + 1) % self.size
        self.full = self.full or self.pos == 0

    def sample(self, batch_size: int, rng: np.random.Generator):
        idx = rng.integers(0, self.size if self.full else self.pos, batch_size)
        return tuple(
            torch.as_tensor(a[idx]) for a in (self.obs, self.actions, self.rewards, self.next_obs, self.dones)
        )


def parse_args(argv: list[str] | None = None) -> Args:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        if f.type == "bool":
            parser.add_argument(flag, action="store_true")
        else:
            parser.add_argument(
                flag, type={"int": int, "float": float, "str": str}[f.type], default=f.default
            )
    return Args(**vars(parser.parse_args(argv)))


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    rng = np.random.default_rng(args.seed)

    env = make_env(args.env_id)
    q_network = QNetwork(env)
    optimizer = torch.optim.Adam(q_network.parameters(), lr=args.learning_rate)
    target_network = QNetwork(env)
    target_network.load_state_dict(q_network.state_dict())
    rb = ReplayBuffer(args.buffer_size, int(np.prod(env.observation_space.shape)))

    start_time = time.time()
    obs, _ = env.reset(seed=args.seed)
    episodes = reached = 0
    for global_step in range(args.total_timesteps):
        epsilon = linear_schedule(
            args.start_e, args.end_e, int(args.exploration_fraction * args.total_timesteps), global_step
        )
        if rng.random() < epsilon:
            action = int(rng.integers(env.action_space.n))
        else:
            with torch.no_grad():
                action = int(q_network(torch.as_tensor(obs, dtype=torch.float32)).argmax())
        next_obs, reward, terminated, truncated, info = env.step(action)
        rb.add(obs, next_obs, action, reward, terminated)
        obs = next_obs
        if terminated or truncated:
            episodes, reached = episodes + 1, reached + int(terminated)
            obs, _ = env.reset()

        if global_step > args.learning_starts and global_step % args.train_frequency == 0:
            b_obs, b_actions, b_rewards, b_next_obs, b_dones = rb.sample(args.batch_size, rng)
            with torch.no_grad():
                target_max = target_network(b_next_obs).max(dim=1).values
                td_target = b_rewards + args.gamma * target_max * (1 - b_dones)
            old_val = q_network(b_obs).gather(1, b_actions.view(-1, 1)).squeeze()
            loss = F.mse_loss(td_target, old_val)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        if global_step % args.target_network_frequency == 0:
            for target_param, param in zip(target_network.parameters(), q_network.parameters()):
                target_param.data.copy_(args.tau * param.data + (1.0 - args.tau) * target_param.data)
        if (global_step + 1) % 1000 == 0:
            sps = (global_step + 1) / (time.time() - start_time)
            print(f"step {global_step + 1}: {sps:.0f} steps/s, episodes {episodes}, reached {reached}")
    train_s = time.time() - start_time
    print(f"trained {args.total_timesteps} steps in {train_s:.1f} s: {episodes} episodes, {reached} reached")

    def greedy(observation: np.ndarray) -> int:
        with torch.no_grad():
            return int(q_network(torch.as_tensor(observation, dtype=torch.float32)).argmax())

    extra = {"generated_sets": (), "long_target_time_limit": None} if args.quick_eval else {}
    result = omniq.evaluate_policy(greedy, env, label=f"cleanrl-dqn-seed{args.seed}", log_dir=None, **extra)
    s = result.scores
    print(
        f"test sets: normalised IQM {s['normalised_iqm']['point']}, complete runs {s['complete_runs']['point']}, "
        f"targets reached {s['targets_reached']['point']}, SCT per set "
        f"{[round(r.sct, 3) for r in result.record.sets]}"
    )
    if result.generated is not None:
        g = result.generated
        print(
            f"generated sets: SCT {g['sct']['point']}, SPL {g['spl']['point']}, success {g['success']['point']}"
        )
    if result.long_limit is not None:
        lim = result.long_limit
        print(f"at {lim['limit_s']:g} s per target: {lim['recovered']} of {lim['misses']} misses reached")
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
