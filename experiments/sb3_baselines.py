"""Deep baselines: Stable-Baselines3 DQN (or PPO) on Table IV's six actions, scored by the study's protocol.

The agent acts in ``omniq/TargetReaching-v0`` through `omniq.gym.DiscreteActions` (Discrete(6): FWD,
BWD, LEFT, RIGHT, CW, CCW, as the paper's learners) and sees what they see, the target's distance
and bearing: the Dict observation is cut to those two keys (FilterObservation) and flattened
(FlattenObservation) into a Box(2), so SB3's plain ``MlpPolicy`` fits. MultiInputPolicy on the whole
Dict would only concatenate the same boxes, and would add the world pose, the twist and the
target's world position, which the tabular learners never see: the comparison is then of the
learner, not of its inputs. Each training episode is a set of 7 targets shown one after another,
drawn like the study's generated sets (`omniq.task.target_sets.draw_sets`) from seeds no test or
validation draw uses. The reward is the task's eq. (3); gamma is the tabular learners' 0.9.

Each trained model then runs greedily through the four shipped test sets with an MCAP log per set,
beside the oracle, and gets the study's scores (normalised IQM, complete runs, targets reached),
each set's SCT, SPL and success, and the smoothness measures (`omniq.study.external`).

    pip install -e ".[sb3]"        # stable-baselines3 and gymnasium; torch comes with SB3
    OMP_NUM_THREADS=1 python experiments/sb3_baselines.py --algo dqn --seeds 0 1 2 --steps 30000 --out sb3-dqn

writes into --out: run.json (the settings), seed-<N>.json (scores, smoothness, training wall time,
env steps per second, control steps), model-seed-<N>.zip, oracle.json, logs/ (the MCAP logs) and
summary.json, pooling every seed in the folder (two processes may share a folder with different
seeds: each pools what is there when it ends; ``--pool-only --seeds ...`` pools chosen seeds again).
Pooled scores carry the study's whole-policy intervals only from 5 seeds on; below that, the per-seed
points and their mean. Only the training imports torch and SB3.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium.wrappers import FilterObservation, FlattenObservation

import omniq.gym  # registers omniq/TargetReaching-v0
from omniq.files import strict_json, write_text
from omniq.study.base.records import JobRecord
from omniq.study.external import evaluate_controller, oracle_runs, summarise
from omniq.task.env import TaskConfig
from omniq.task.evaluation import TestSet, shipped_test_sets
from omniq.task.target_sets import TARGETS_PER_SET, TEST_SEED, VALIDATION_SEED, draw_sets

# ---- Settings: everything that matters is here. -----------------------------------------------------
OBSERVATION = ("target_distance", "target_angle")  # what the paper's learners see
HYPERPARAMETERS: dict[str, dict[str, Any]] = {
    # For a 30k-step budget: the whole run fits the buffer; learning from step 1000; epsilon from 1 to
    # the tabular learners' floor 0.05 over the first 30 %; gamma as the tabular learners (0.9).
    "dqn": {
        "learning_rate": 5e-4,
        "buffer_size": 30_000,
        "learning_starts": 1_000,
        "batch_size": 64,
        "gamma": 0.9,
        "train_freq": 4,
        "gradient_steps": 1,
        "target_update_interval": 1_000,
        "exploration_fraction": 0.3,
        "exploration_initial_eps": 1.0,
        "exploration_final_eps": 0.05,
        "policy_kwargs": {"net_arch": [64, 64]},
    },
    "ppo": {
        "learning_rate": 3e-4,
        "n_steps": 1_024,
        "batch_size": 64,
        "n_epochs": 10,
        "gamma": 0.9,
        "gae_lambda": 0.95,
        "ent_coef": 0.01,
        "policy_kwargs": {"net_arch": [64, 64]},
    },
}
SETTINGS_FILE = "run.json"  # marks a folder as this script's
PROGRESS_EVERY = 1_000  # control steps between progress lines
MIN_SEEDS_FOR_INTERVALS = 5  # the pooled scores have intervals from this many seeds on


# ---- The environment. ---------------------------------------------------------------------------------
def training_targets(seed: int, episode: int) -> TestSet:
    """Episode `episode`'s targets for run seed `seed`: one set drawn as the study's generated sets,
    from a seed (10,000 (seed + 1) + episode) that neither the test nor the validation draw uses."""
    draw = 10_000 * (seed + 1) + episode
    assert draw not in (TEST_SEED, VALIDATION_SEED)
    return draw_sets(1, draw, prefix="T")[0]


class TrainingTargets(gymnasium.Wrapper):
    """Each reset shows the next of `training_targets(seed, 0)`, `(seed, 1)`, ... (changes no space)."""

    def __init__(self, env: gymnasium.Env, seed: int) -> None:
        super().__init__(env)
        self.seed, self.episodes = seed, 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        targets = training_targets(self.seed, self.episodes).targets
        self.episodes += 1
        return self.env.reset(seed=seed, options={"targets": [list(t) for t in targets], **(options or {})})


def make_env(training_seed: int | None = None) -> gymnasium.Env:
    """The env the agent acts in: Discrete(6) actions, a Box(2) of (target_angle, target_distance);
    with `training_seed`, each episode on fresh training targets (`TrainingTargets`), with the time
    limit of a whole set (the env's default is that of its default single target)."""
    task = TaskConfig()
    limit = TARGETS_PER_SET * task.target_time_limit + task.control_period
    env = gymnasium.make(omniq.gym.ENV_ID, task=task, time_limit=limit)
    env = omniq.gym.DiscreteActions(FlattenObservation(FilterObservation(env, list(OBSERVATION))))
    return env if training_seed is None else TrainingTargets(env, training_seed)


# ---- A model as the study's controller, and its scores. ---------------------------------------------
def controller_of(model: Any, env: gymnasium.Env | None = None):
    """The study's controller acting as `model` does: anything with SB3's ``predict(obs,
    deterministic=True) -> (action, state)``, greedily."""
    return omniq.gym.policy_controller(
        lambda obs: int(model.predict(obs, deterministic=True)[0]), env if env is not None else make_env()
    )


def set_measures(record: JobRecord, oracle: JobRecord) -> list:
    """Per set: elapsed time, over the oracle's, targets reached, success, SPL and SCT."""
    rows = []
    for run, best in zip(record.sets, oracle.sets):
        sct, spl, success = run.sct, run.spl, run.success
        rows.append(
            {
                "name": run.name,
                "elapsed_s": round(run.elapsed_s, 3),
                "normalised": round(run.elapsed_s / best.elapsed_s, 4),
                "reached": run.reached,
                "targets": run.targets,
                "success": round(success, 4),
                "spl": round(spl, 4),
                "sct": round(sct, 4),
                "log": run.log,
            }
        )
    return rows


def evaluate_model(
    model: Any,
    *,
    label: str,
    oracle: JobRecord,
    test_sets: Sequence[TestSet] | None = None,
    log_dir: str | Path | None = "logs",
    seed: int = 0,
    metadata: dict | None = None,
) -> tuple[JobRecord, dict]:
    """`model` through the test sets (default: the four shipped ones) beside `oracle` (on the same
    sets), each set logged under `log_dir`: its record and a JSON-ready report (scores, per-set
    measures, smoothness)."""
    sets = list(test_sets) if test_sets is not None else shipped_test_sets()
    controller = controller_of(model)
    result = evaluate_controller(
        controller, label=label, test_sets=sets, log_dir=log_dir, seed=seed, metadata=metadata, oracle=oracle
    )
    report = {
        "scores": result.scores,
        "sets": set_measures(result.record, oracle),
        "smoothness": result.smoothness,
    }
    return result.record, report


def pooled(seed_reports: Sequence[dict], oracle: JobRecord) -> dict:
    """Seeds of one method pooled: the per-seed points and their mean, and the study's scores and
    smoothness over all (seed, set) runs (`summarise`), with its whole-policy intervals only from
    `MIN_SEEDS_FOR_INTERVALS` seeds on (fewer: points only)."""
    records = [JobRecord.from_dict(r["record"]) for r in seed_reports]
    per_seed = {
        r["seed"]: {
            **{
                k: v["point"]
                for k, v in r["scores"].items()
                if isinstance(v, dict) and k not in ("sct", "success")
            },
            "sct": round(float(np.mean([s["sct"] for s in r["sets"]])), 4),
            "success": round(float(np.mean([s["success"] for s in r["sets"]])), 4),
            **{k: v["point"] for k, v in r["smoothness"].items() if v is not None},
        }
        for r in seed_reports
    }
    keys = next(iter(per_seed.values())).keys() if per_seed else ()
    mean = {k: round(float(np.mean([p[k] for p in per_seed.values()])), 4) for k in keys}
    summary = summarise(records, oracle)
    if len(records) < MIN_SEEDS_FOR_INTERVALS:  # a bootstrap over 3 policies is no interval
        summary = {
            part: {k: {"point": v["point"]} if isinstance(v, dict) else v for k, v in values.items()}
            for part, values in summary.items()
            if values is not None
        }
    intervals = len(records) >= MIN_SEEDS_FOR_INTERVALS
    return {"seeds": sorted(per_seed), "per_seed": per_seed, "mean": mean, "intervals": intervals, **summary}


# ---- Training: the only part that needs torch and SB3. ----------------------------------------------
def train(algo: str, seed: int, steps: int, log=print):
    """An SB3 `algo` model trained for `steps` control steps on `make_env(seed)`; (model, wall s)."""
    import torch  # torch and SB3 only here: the glue above runs without them
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)

    class Progress(BaseCallback):
        def _on_training_start(self) -> None:
            self.start, self.reached, self.targets, self.returns, self.ret = (
                time.perf_counter(),
                0,
                0,
                [],
                0.0,
            )

        def _on_step(self) -> bool:
            self.ret += float(self.locals["rewards"][0])
            if self.locals["dones"][0]:
                info = self.locals["infos"][0]
                self.reached, self.targets = (
                    self.reached + info["targets_reached"],
                    self.targets + info["targets"],
                )
                self.returns, self.ret = [*self.returns, self.ret], 0.0
            if self.num_timesteps % PROGRESS_EVERY == 0:
                rate = self.num_timesteps / (time.perf_counter() - self.start)
                recent = f"{np.mean(self.returns[-10:]):.1f}" if self.returns else "-"
                log(
                    f"[{algo} seed {seed}] {self.num_timesteps}/{steps} steps, {rate:.0f} steps/s, "
                    f"episodes {len(self.returns)}, return (last 10) {recent}, "
                    f"targets reached {self.reached}/{self.targets}"
                )
                self.reached = self.targets = 0
            return True

    cls = {"dqn": DQN, "ppo": PPO}[algo]
    policy = "MlpPolicy"
    model = cls(policy, make_env(seed), seed=seed, device="cpu", verbose=0, **HYPERPARAMETERS[algo])
    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=Progress())
    return model, time.perf_counter() - start


def load_model(algo: str, path: Path) -> Any:
    """The SB3 `algo` model saved at `path` (imports SB3 and torch)."""
    import torch
    from stable_baselines3 import DQN, PPO

    torch.set_num_threads(1)
    return {"dqn": DQN, "ppo": PPO}[algo].load(path, device="cpu")


# ---- The run. -------------------------------------------------------------------------------------------
def check_out(out: Path, settings: dict) -> str | None:
    """Why `out` cannot take this run (None: it can): a non-empty folder that is not this script's,
    or this script's with other settings."""
    if not out.exists() or not any(out.iterdir()):
        return None
    marker = out / SETTINGS_FILE
    if not marker.is_file():
        return f"{out} is not empty and not an sb3_baselines folder ({SETTINGS_FILE} missing): choose another --out"
    try:
        theirs = json.loads(marker.read_text())
    except (OSError, ValueError):
        return f"{marker} is unreadable: choose another --out"
    if theirs != settings:
        return f"{out} holds an sb3_baselines run with other settings (see {marker}): choose another --out"
    return None


def load_oracle(out: Path, fresh: bool = False) -> JobRecord:
    """The oracle's runs through the shipped sets, logged under <out>/logs once and kept in oracle.json
    (a second process sharing `out` waits for the first one's); `fresh`: run them again first."""
    import fcntl

    path = out / "oracle.json"
    with open(out / ".oracle.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if path.is_file() and not fresh:
            return JobRecord.from_dict(json.loads(path.read_text()))
        oracle = oracle_runs(log_dir=out / "logs")
        write_text(path, strict_json(oracle.to_dict()))
        return oracle


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--algo", choices=sorted(HYPERPARAMETERS), default="dqn", help="SB3 learner (default dqn)"
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="run seeds (default 0 1 2)")
    parser.add_argument(
        "--steps", type=int, default=30_000, help="control steps (env steps) per seed (default 30000)"
    )
    parser.add_argument(
        "--out",
        required=True,
        type=Path,
        help="folder for the results (see above); refused if not empty and not this script's",
    )
    parser.add_argument(
        "--pool-only",
        action="store_true",
        help="train nothing: pool --seeds of --out into summary-seeds-<seeds>.json",
    )
    parser.add_argument(
        "--evaluate-only",
        action="store_true",
        help="train nothing: run the saved models of --seeds in --out (and the oracle) through the test "
        "sets again, on this code, and pool them (their training's wall time is kept)",
    )
    args = parser.parse_args(argv)
    if args.steps < 1 or min(args.seeds) < 0:
        parser.error("--steps must be at least 1 and seeds at least 0")
    settings = {
        "script": "sb3_baselines",
        "algo": args.algo,
        "steps": args.steps,
        **HYPERPARAMETERS[args.algo],
    }
    settings["observation"], settings["actions"] = list(OBSERVATION), "omniq.gym.DiscreteActions (Table IV)"
    problem = check_out(args.out, json.loads(json.dumps(settings)))
    if args.pool_only and problem is None:
        missing = [s for s in args.seeds if not (args.out / f"seed-{s}.json").is_file()]
        problem = f"{args.out} holds no seed(s) {missing} to pool" if missing else None
        if problem is None:
            return pool(args.out, args.seeds, f"summary-seeds-{'-'.join(map(str, args.seeds))}.json")
    elif args.evaluate_only and problem is None:
        missing = [s for s in args.seeds if not (args.out / f"model-seed-{s}.zip").is_file()]
        missing += [s for s in args.seeds if not (args.out / f"seed-{s}.json").is_file()]
        problem = (
            f"{args.out} holds no saved model and seed JSON of seed(s) {sorted(set(missing))}"
            if missing
            else None
        )
    elif problem is None:
        done = [s for s in args.seeds if (args.out / f"seed-{s}.json").exists()]
        problem = (
            f"{args.out} already holds seed(s) {done}: choose other seeds or another --out" if done else None
        )
    if problem is not None:
        print(problem, file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / SETTINGS_FILE, strict_json(settings))
    oracle = load_oracle(args.out, fresh=args.evaluate_only)

    def log(line: str) -> None:
        print(f"{time.strftime('%H:%M:%S')} {line}", flush=True)

    for seed in args.seeds:
        if args.evaluate_only:
            log(f"evaluating the saved {args.algo} model of seed {seed} again")
            model = load_model(args.algo, args.out / f"model-seed-{seed}.zip")
            trained = json.loads((args.out / f"seed-{seed}.json").read_text())
            wall = trained["training_wall_s"]
        else:
            log(f"training {args.algo} seed {seed} for {args.steps} control steps")
            model, wall = train(args.algo, seed, args.steps, log)
            model.save(args.out / f"model-seed-{seed}.zip")
            log(
                f"trained in {wall:.0f} s ({args.steps / wall:.1f} env steps/s); evaluating on the shipped sets"
            )
        write_seed(args, seed, model, wall, oracle, log)

    seeds = sorted(int(p.stem.split("-")[1]) for p in args.out.glob("seed-*.json"))
    return pool(args.out, seeds, "summary.json")


def write_seed(args: argparse.Namespace, seed: int, model: Any, wall: float, oracle: JobRecord, log) -> None:
    """`model` (trained in `wall` s) through the test sets: <out>/seed-<seed>.json."""
    meta = {"method": f"sb3-{args.algo}", "algo": args.algo, "training_steps": args.steps, "seed": seed}
    record, report = evaluate_model(
        model,
        label=f"sb3-{args.algo}-seed{seed}",
        oracle=oracle,
        log_dir=args.out / "logs",
        metadata=meta,
    )
    report = {
        "algo": args.algo,
        "seed": seed,
        "control_steps": int(model.num_timesteps),
        "training_wall_s": round(wall, 2),
        "env_steps_per_s": round(model.num_timesteps / wall, 2),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        **report,
        "record": record.to_dict(),
    }
    write_text(args.out / f"seed-{seed}.json", strict_json(report))
    s = report["scores"]
    log(
        f"seed {seed}: normalised IQM {s['normalised_iqm']['point']}, complete runs "
        f"{s['complete_runs']['point']}, targets reached {s['targets_reached']['point']}"
    )


def pool(out: Path, seeds: Sequence[int], name: str) -> int:
    """Pool the seed JSONs of `seeds` in `out` into `out/name`."""
    reports = [json.loads((out / f"seed-{s}.json").read_text()) for s in seeds]
    oracle = JobRecord.from_dict(json.loads((out / "oracle.json").read_text()))
    summary = pooled(reports, oracle)
    summary["oracle_sets"] = [{"name": s.name, "elapsed_s": round(s.elapsed_s, 3)} for s in oracle.sets]
    write_text(out / name, strict_json(summary))
    print(f"pooled seeds {summary['seeds']}: mean {summary['mean']} -> {out / name}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
