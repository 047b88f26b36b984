"""Deep baselines on the right problem: Stable-Baselines3 DQN, PPO (and SAC) on omniq/TargetReaching-v1.

Each training episode is one target around the robot at rest, drawn as the tabular learners'
random-target episodes are (`omniq.gym.RandomTarget`, from the env's seeded ``np_random``), and
terminated when reached: the MDP the paper's learners solve. DQN and PPO act with Table IV's six
actions (`omniq.gym.DiscreteActions`), SAC with the continuous Box twist; all see what the tabular
learners see, the target's distance and bearing (FilterObservation + FlattenObservation: a Box(2)).

    pip install -e ".[sb3]"
    export OMP_NUM_THREADS=1
    python experiments/sb3_baselines.py tune --algo dqn --out findings/deep-baselines    # SEARCH x TUNE_SEEDS
    python experiments/sb3_baselines.py final --algo dqn --out findings/deep-baselines   # best, FINAL_SEEDS
    python experiments/sb3_baselines.py pool --out findings/deep-baselines               # results.json, RUN.md

The search (`SEARCH`, stated here before any run): per algorithm at least 6 configurations, SB3's
defaults among them, each trained with seeds 0 and 1 for 30,000 control steps; the best is the one
whose final models score the highest mean SCT on the tuning sets, as `omniq tune` selects (validation
sets 1-4, `tuning_sets`: each seed's mean SCT over them, then the mean over seeds). `final` trains it
with the 5 fresh seeds 100-104 for 150,000 control steps and runs each through `omniq.evaluate_policy`
(the 4 test sets beside the oracle, logged; the 16 generated sets; the runs with a miss again at 60 s).

Checkpoints as the tabular curves' (`omniq.task.checkpoints`: the greedy policy on validation sets 5-8,
`curve_sets`, never the sets that select) at log-spaced steps from 500 (`checkpoint_steps`; a final's
also at the budget-5000 study's steps). Each seed is resumable: its results go into one JSON file,
written atomically; a rerun skips the seeds written, and a final seed killed in its evaluation is
evaluated again from its saved model. --out holds run.json (the marker), oracle.json, tune/<algo>/
<config>/seed-<N>.json, final/<algo>/seed-<N>.json and model-seed-<N>.zip, and `pool`'s results.json,
learning_curves.png and RUN.md (`pool` refuses a partial run without --partial); MCAP logs go to --logs
(default <out>/logs: .gitignore keeps them out of findings/). Only `train` and `load` import torch.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium.wrappers import FilterObservation, FlattenObservation

import omniq
import omniq.gym  # registers omniq/TargetReaching-v1
from omniq.files import atomic_path, strict_json, write_text
from omniq.study.analysis.curves import late_window
from omniq.study.baselines import (
    best_of,
    check_out,
    completeness,
    done_seeds,
    load_oracle,
    pool_algorithms,
    pool_problem,
    pooled_by,
    tabular_entry,
    tabular_study,
    tuning_table,
)
from omniq.study.design.factorial import checkpoints as log_spaced
from omniq.study.design.study import CURVE_FIRST_SET
from omniq.study.design.tuning import DEFAULT_VALIDATION_SETS
from omniq.study.report.baselines import FIGURE, curves_figure, run_md
from omniq.task.evaluation import TestSet, evaluate
from omniq.task.target_sets import shipped_generated_sets
from omniq.task.training import TrainingConfig

OBSERVATION = ("target_distance", "target_angle")  # what the paper's learners see
DISCRETE = {"dqn": True, "ppo": True, "sac": False}  # Table IV's six actions, or the Box twist
NET = {"policy_kwargs": {"net_arch": [64, 64]}}
# The former baselines' settings: gamma as the tabular learners', DQN's epsilon 1 -> 0.05 over 30 %.
DQN_STUDY = {"learning_rate": 5e-4, "buffer_size": 30_000, "learning_starts": 1_000, "batch_size": 64}
DQN_STUDY |= {"gamma": 0.9, "target_update_interval": 1_000, "exploration_fraction": 0.3, **NET}
PPO_STUDY = {"n_steps": 1_024, "batch_size": 64, "gamma": 0.9, "ent_coef": 0.01, **NET}
# The search space, per algorithm: name -> SB3 keywords ({} = SB3's defaults, gamma 0.99 included).
SEARCH: dict[str, dict[str, dict[str, Any]]] = {
    "dqn": {
        "defaults": {},
        "study": DQN_STUDY,
        "study-gamma0.99": {**DQN_STUDY, "gamma": 0.99},
        "study-lr1e-3": {**DQN_STUDY, "learning_rate": 1e-3},
        "study-target250": {**DQN_STUDY, "target_update_interval": 250},
        "study-explore0.5": {**DQN_STUDY, "exploration_fraction": 0.5},
        "study-net128": {**DQN_STUDY, "policy_kwargs": {"net_arch": [128, 128]}},
    },
    "ppo": {
        "defaults": {},
        "study": PPO_STUDY,
        "study-gamma0.99": {**PPO_STUDY, "gamma": 0.99},
        "study-ent0": {**PPO_STUDY, "ent_coef": 0.0},
        "study-lr1e-3": {**PPO_STUDY, "learning_rate": 1e-3},
        "study-nsteps256": {**PPO_STUDY, "n_steps": 256},
        "study-nsteps2048": {**PPO_STUDY, "n_steps": 2_048},
    },
    "sac": {  # the third, where the budget allows
        "defaults": {},
        "gamma0.9": {"gamma": 0.9},
        "gamma0.9-lr1e-3": {"gamma": 0.9, "learning_rate": 1e-3},
        "gamma0.9-batch64": {"gamma": 0.9, "batch_size": 64},
        "gamma0.9-starts1000": {"gamma": 0.9, "learning_starts": 1_000},
        "gamma0.9-net64": {"gamma": 0.9, **NET},
    },
}
TUNE_SEEDS, TUNE_STEPS = (0, 1), 30_000
FINAL_SEEDS, FINAL_STEPS = (100, 101, 102, 103, 104), 150_000
# findings/budget-5000's --checkpoint-at (its RUN.md; test_sb3_glue checks them against its results.json)
TABULAR_CHECKPOINTS = (250, 500, 1_000, 1_500, 2_000, 3_000, 4_000, 5_000)
POOLED = ("dqn", "ppo")  # the algorithms a pool needs (SAC where the budget allows)
TABULAR_SOURCE = "findings/budget-5000"  # the tabular study the curves and SCT are set beside
TABULAR_STUDY = Path(__file__).resolve().parents[1] / TABULAR_SOURCE
TUNED_SOURCE = "findings/tuning/at-best"  # the same study at each tabular method's tuned settings
TUNED_STUDY = Path(__file__).resolve().parents[1] / TUNED_SOURCE
SETTINGS_FILE = "run.json"  # marks a folder as this script's
SETTINGS = {"script": "sb3_baselines", "format": 3, "env": omniq.gym.REACHING_ID, "observation": OBSERVATION}


# ---- The environment and a model as a policy. -------------------------------------------------------
def make_env(algo: str) -> gymnasium.Env:
    """v1 as the agent sees it: a Box(2) of (target_angle, target_distance); DiscreteActions for DQN/PPO."""
    env = FlattenObservation(FilterObservation(gymnasium.make(omniq.gym.REACHING_ID), list(OBSERVATION)))
    return omniq.gym.DiscreteActions(env) if DISCRETE[algo] else env


def greedy(model: Any, algo: str) -> Callable[[np.ndarray], Any]:
    """The deterministic policy of anything with SB3's ``predict(obs, deterministic=True) -> (action, _)``."""
    if DISCRETE[algo]:
        return lambda obs: int(model.predict(obs, deterministic=True)[0])
    return lambda obs: np.asarray(model.predict(obs, deterministic=True)[0], dtype=np.float32)


# ---- Checkpoints: the tabular learners' protocol at log-spaced steps. ----------------------------------
def checkpoint_steps(budget: int, tabular: bool = False) -> list[int]:
    """The control steps of the checkpoints of a `budget`-step training: the factorial study's log-spaced
    1-2-5 steps from 500 below the budget, and the budget; with `tabular`, also the budget-5000 study's
    steps from 500 (`TABULAR_CHECKPOINTS`) below the budget, so its curves and these share points."""
    extra = [s for s in TABULAR_CHECKPOINTS if log_spaced(budget)[0] <= s < budget] if tabular else []
    return sorted({*log_spaced(budget), *extra})


def curve_sets() -> list[TestSet]:
    """The learning curves' validation sets: the tabular curves' (5-8), never those tuning selects on."""
    return shipped_generated_sets("validation")[
        CURVE_FIRST_SET : CURVE_FIRST_SET + TrainingConfig.checkpoint_sets
    ]


def tuning_sets() -> list[TestSet]:
    """The validation sets the search selects on: `omniq tune`'s (1-4)."""
    return shipped_generated_sets("validation")[:DEFAULT_VALIDATION_SETS]


def validation_point(model: Any, algo: str, steps: int, sets: Sequence[TestSet]) -> dict:
    """The greedy policy on `sets` now: mean SCT (`score`), share of targets reached, each set's SCT."""
    controller = omniq.gym.policy_controller(greedy(model, algo), make_env(algo))
    results = [evaluate(controller, s) for s in sets]
    return {
        "control_steps": steps,
        "score": round(sum(r.sct for r in results) / len(results), 6),
        "success": round(sum(r.reached for r in results) / sum(r.targets for r in results), 6),
        "sets": {s.name: round(r.sct, 6) for s, r in zip(sets, results)},
    }


def late_score(curve: Sequence[dict]) -> float:
    """The mean score over the last quarter of the checkpoints, as the tabular curves' late score."""
    return float(late_window(np.array([[p["score"] for p in curve]])).mean())


# ---- Training and loading: the only parts that need torch and SB3. ----------------------------------
Trainer = Callable[[str, dict, int, int, Sequence[int], Callable[[Any, int], None]], tuple[Any, float]]
Loader = Callable[[str, Path], Any]


def _algorithms() -> dict[str, Any]:
    import torch  # torch and SB3 only here: the glue runs without them
    from stable_baselines3 import DQN, PPO, SAC

    torch.set_num_threads(1)
    return {"dqn": DQN, "ppo": PPO, "sac": SAC}


def train(
    algo: str, config: dict, seed: int, steps: int, at: Sequence[int], checkpoint: Callable[[Any, int], None]
):
    """An SB3 `algo` model with `config` trained for `steps` control steps on `make_env(algo)` (seeded
    with `seed`, the env's targets too), `checkpoint(model, steps)` called at each of `at`; (model,
    training wall s, the checkpoints excluded)."""
    algorithms = _algorithms()
    from stable_baselines3.common.callbacks import BaseCallback

    due = set(at)

    class Checkpoints(BaseCallback):
        spent = 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps in due:
                start = time.perf_counter()
                checkpoint(self.model, self.num_timesteps)
                self.spent += time.perf_counter() - start
            return self.num_timesteps < steps  # exactly `steps`: PPO's last rollout is cut, not trained on

    env = make_env(algo)  # SB3 seeds its first reset with `seed`: the targets' stream
    model = algorithms[algo]("MlpPolicy", env, seed=seed, device="cpu", **config)
    callback, start = Checkpoints(), time.perf_counter()
    model.learn(total_timesteps=steps, callback=callback)
    return model, time.perf_counter() - start - callback.spent


def load(algo: str, path: Path) -> Any:
    """The SB3 `algo` model saved at `path` (a final seed's, to evaluate it again)."""
    return _algorithms()[algo].load(path, device="cpu")


def save(model: Any, path: Path) -> None:
    """`model` (anything with SB3's ``save(file)``) written atomically to `path`."""
    with atomic_path(path) as tmp, tmp.open("wb") as file:
        model.save(file)


def run_seed(
    algo: str,
    name: str,
    seed: int,
    steps: int,
    trainer: Trainer,
    log: Callable[[str], None],
    at: Sequence[int] | None = None,
) -> tuple[Any, dict]:
    """Train one seed with checkpoints on `curve_sets` at `at` (default `checkpoint_steps(steps)`):
    (model, its JSON-ready report: curve, late score, wall time)."""
    curve: list[dict] = []
    sets, checkpoints_cpu = curve_sets(), [0.0]

    def checkpoint(model: Any, steps_now: int) -> None:
        start = time.process_time()
        curve.append(validation_point(model, algo, steps_now, sets))
        checkpoints_cpu[0] += time.process_time() - start
        log(f"[{algo} {name} seed {seed}] {steps_now} steps: curve SCT {curve[-1]['score']:.3f}")

    at = list(at or checkpoint_steps(steps))
    cpu = time.process_time()
    model, wall = trainer(algo, SEARCH[algo][name], seed, steps, at, checkpoint)
    cpu = time.process_time() - cpu - checkpoints_cpu[0]  # this process's CPU s: what a shared core hides
    report = {
        "algo": algo,
        "config": name,
        "hyperparameters": SEARCH[algo][name],
        "seed": seed,
        "control_steps": steps,
        "training_wall_s": round(wall, 2),
        "env_steps_per_s": round(steps / wall, 2) if wall > 0 else None,
        "training_cpu_s": round(cpu, 2),
        "checkpoints_cpu_s": round(checkpoints_cpu[0], 2),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "curve_sets": [s.name for s in sets],
        "curve": curve,
        "late_score": round(late_score(curve), 6) if curve else None,
    }
    return model, report


# ---- The stages. -------------------------------------------------------------------------------------
def tune(
    out: Path, algo: str, configs: Sequence[str], seeds: Sequence[int], steps: int, trainer, log
) -> None:
    """Each configuration x seed, skipping those already written."""
    for name in configs:
        for seed in seeds:
            path = out / "tune" / algo / name / f"seed-{seed}.json"
            if path.is_file():
                log(f"[{algo} {name} seed {seed}] done already: {path}")
                continue
            model, report = run_seed(algo, name, seed, steps, trainer, log)
            report["selection"] = validation_point(model, algo, steps, tuning_sets())
            log(f"[{algo} {name} seed {seed}] selection SCT {report['selection']['score']:.3f}")
            write_text(path, strict_json(report))


def best_config(out: Path, algo: str) -> str | None:
    """The configuration with the highest mean selection score (`best_of`; None: none tuned)."""
    return best_of(tuning_table(out / "tune" / algo, SEARCH[algo]))


def final(
    out: Path,
    algo: str,
    name: str,
    seeds: Sequence[int],
    steps: int,
    trainer: Trainer,
    log: Callable[[str], None],
    evaluation: dict,
    loader: Loader = load,
) -> None:
    """`name` trained with each of `seeds` (checkpoints also at the tabular study's steps) and evaluated
    by `omniq.evaluate_policy` (with `evaluation`, ``log_dir`` included), skipping the seeds done; a
    seed trained but not evaluated (its model and trained-seed-<N>.json kept) is evaluated again."""
    oracle = load_oracle(out / "oracle.json", evaluation.get("test_sets"))
    for seed in seeds:
        path = out / "final" / algo / f"seed-{seed}.json"
        trained, saved = path.with_name(f"trained-seed-{seed}.json"), path.with_name(f"model-seed-{seed}.zip")
        if path.is_file():
            log(f"[{algo} final seed {seed}] done already: {path}")
            continue
        if trained.is_file() and saved.is_file():
            model, report = loader(algo, saved), json.loads(trained.read_text())
            log(f"[{algo} final seed {seed}] trained already, evaluating {saved}")
        else:
            model, report = run_seed(algo, name, seed, steps, trainer, log, checkpoint_steps(steps, True))
            save(model, saved)
            write_text(trained, strict_json(report))
        result = omniq.evaluate_policy(
            greedy(model, algo),
            make_env(algo),
            label=f"sb3-{algo}-seed{seed}",
            oracle=oracle,
            metadata={"method": f"sb3-{algo}", "config": name, "seed": seed},
            **evaluation,
        )
        report.update(evaluation=result.as_dict(), sct=[round(s.sct, 6) for s in result.record.sets])
        write_text(path, strict_json(report))
        trained.unlink()
        log(f"[{algo} final seed {seed}] test normalised IQM {result.scores['normalised_iqm']['point']}")


def pool(out: Path, tabular: Path = TABULAR_STUDY, tuned: Path | None = TUNED_STUDY) -> dict:
    """results.json (the search, its choice, each algorithm's final seeds pooled with the study's
    intervals, curves, costs and comparisons with the tabular study at `tabular`, and the curves of
    that study at the tabular methods' tuned settings, `tuned`; whether every planned seed is in), the
    learning-curve figure and RUN.md in `out`."""
    curves, runs = tabular_study(tabular)
    complete, note = completeness(done_seeds(out, POOLED), FINAL_SEEDS)
    plan = {"search": SEARCH, "tune_seeds": TUNE_SEEDS, "tune_steps": TUNE_STEPS}
    plan |= {"final_seeds": FINAL_SEEDS, "final_steps": FINAL_STEPS}
    sets = {"tuning_sets": [s.name for s in tuning_sets()], "curve_sets": [s.name for s in curve_sets()]}
    results = {**SETTINGS, "complete": complete, "note": note, **plan, **sets, "pooled": pooled_by()}
    results["tabular"] = tabular_entry(curves, TABULAR_SOURCE)
    if tuned is not None:
        results["tabular_tuned"] = tabular_entry(tabular_study(tuned)[0], TUNED_SOURCE)
    oracle = load_oracle(out / "oracle.json")
    results["algorithms"] = pool_algorithms(out, SEARCH, oracle, runs, curves["budget_steps"])
    write_text(out / "results.json", strict_json(results))
    curves_figure(results, out / FIGURE)
    write_text(out / "RUN.md", run_md(results, "python experiments/sb3_baselines.py"))
    return results


def main(argv: list[str] | None = None, trainer: Trainer = train) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("stage", choices=("tune", "final", "pool"))
    parser.add_argument("--algo", choices=sorted(SEARCH), default="dqn")
    parser.add_argument("--out", required=True, type=Path, help="the results folder (see above)")
    parser.add_argument("--configs", nargs="+", help="tune: these configurations only (default all)")
    parser.add_argument("--config", help="final: this configuration (default: the best tuned)")
    parser.add_argument("--seeds", type=int, nargs="+", help="default: 0 1 (tune), 100-104 (final)")
    parser.add_argument("--steps", type=int, help="control steps per seed (default 30000 tune, 150000 final)")
    parser.add_argument("--logs", type=Path, help="final: the MCAP logs' folder (default OUT/logs)")
    parser.add_argument("--partial", action="store_true", help="pool: before every final seed is done")
    args = parser.parse_args(argv)
    problem = check_out(args.out, SETTINGS, SETTINGS_FILE)
    names = args.configs or ([args.config] if args.config else [])
    if problem is None and [n for n in names if n not in SEARCH[args.algo]]:
        problem = f"{args.algo} has no configuration {names}; it has {', '.join(SEARCH[args.algo])}"
    if problem is None and (args.steps is not None and args.steps < 1 or min(args.seeds or [0]) < 0):
        problem = "--steps must be at least 1 and seeds at least 0"
    untuned = args.stage == "final" and not args.config and best_config(args.out, args.algo) is None
    if problem is None and untuned:
        problem = f"{args.out} holds no tuning of {args.algo}: run tune first, or name --config"
    if problem is None and args.stage == "pool" and not (args.out / SETTINGS_FILE).is_file():
        problem = f"{args.out} holds no sb3_baselines results to pool"
    if problem is None and args.stage == "pool":
        problem = pool_problem(args.out, done_seeds(args.out, POOLED), FINAL_SEEDS, args.partial)
    if problem is not None:
        print(problem, file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / SETTINGS_FILE, strict_json(SETTINGS))

    def log(line: str) -> None:
        print(f"{time.strftime('%H:%M:%S')} {line}", flush=True)

    if args.stage == "tune":
        seeds, steps = args.seeds or TUNE_SEEDS, args.steps or TUNE_STEPS
        tune(args.out, args.algo, args.configs or list(SEARCH[args.algo]), seeds, steps, trainer, log)
    elif args.stage == "final":
        name = args.config or best_config(args.out, args.algo)
        seeds, steps = args.seeds or FINAL_SEEDS, args.steps or FINAL_STEPS
        final(
            args.out, args.algo, name, seeds, steps, trainer, log, {"log_dir": args.logs or args.out / "logs"}
        )
    else:
        pool(args.out)
        log(f"pooled -> {args.out / 'results.json'}, {args.out / 'RUN.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
