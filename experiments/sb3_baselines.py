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
(the four test sets beside the oracle, with MCAP logs; the 16 generated test sets; the runs with a
miss again at 60 s).

Checkpoints as the tabular learners' curves (`omniq.task.checkpoints`: the greedy policy on validation
sets 5-8, `curve_sets`, never the sets that select; mean SCT and share reached) at log-spaced control
steps from 500 (`checkpoint_steps`: the factorial study's 1-2-5 steps; a final's also at the tabular
budget-5000 study's steps, so both curves share points). Each seed is resumable: its results go into
one JSON file, written atomically when it is done; a rerun skips the seeds written, and a final seed
killed in its evaluation is evaluated again from its saved model. --out holds run.json (the marker),
oracle.json, tune/<algo>/<config>/seed-<N>.json, final/<algo>/seed-<N>.json and model-seed-<N>.zip,
results.json and RUN.md (`pool`); MCAP logs go to --logs (default <out>/logs, which .gitignore keeps out
of findings/). Only `train` and `load` import torch and SB3.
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
from omniq.study.base.records import JobRecord
from omniq.study.design.factorial import checkpoints as log_spaced
from omniq.study.design.study import CURVE_FIRST_SET
from omniq.study.design.tuning import DEFAULT_VALIDATION_SETS
from omniq.study.external import LONG_TARGET_TIME_LIMIT, oracle_runs, summarise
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
    """The mean score over the last quarter of the checkpoints (at least one)."""
    tail = curve[-max(1, len(curve) // 4) :]
    return float(np.mean([p["score"] for p in tail]))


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
    sets = curve_sets()

    def checkpoint(model: Any, steps_now: int) -> None:
        curve.append(validation_point(model, algo, steps_now, sets))
        log(f"[{algo} {name} seed {seed}] {steps_now} steps: curve SCT {curve[-1]['score']:.3f}")

    at = list(at or checkpoint_steps(steps))
    model, wall = trainer(algo, SEARCH[algo][name], seed, steps, at, checkpoint)
    report = {
        "algo": algo,
        "config": name,
        "hyperparameters": SEARCH[algo][name],
        "seed": seed,
        "control_steps": steps,
        "training_wall_s": round(wall, 2),
        "env_steps_per_s": round(steps / wall, 2) if wall > 0 else None,
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "curve_sets": [s.name for s in sets],
        "curve": curve,
        "late_score": round(late_score(curve), 6) if curve else None,
    }
    return model, report


# ---- The stages. -------------------------------------------------------------------------------------
def check_out(out: Path) -> str | None:
    """Why `out` cannot take this run (None: it can): a non-empty folder that is not this script's."""
    if not out.exists() or not any(out.iterdir()):
        return None
    marker = out / SETTINGS_FILE
    try:
        theirs = json.loads(marker.read_text()) if marker.is_file() else None
    except (OSError, ValueError):
        theirs = None
    if not isinstance(theirs, dict) or theirs.get("script") != SETTINGS["script"]:
        return f"{out} is not empty and not an sb3_baselines folder ({SETTINGS_FILE}): choose another --out"
    if theirs.get("format") != SETTINGS["format"]:
        return f"{out} holds an sb3_baselines run of another format (see {marker}): choose another --out"
    return None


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


def tuning_table(out: Path, algo: str) -> dict[str, dict]:
    """Per configuration with results: its seeds' selection scores (the final models' mean SCT on the
    tuning sets) and their mean, and its seeds' late curve scores (on the curve sets: not selected on)."""
    table = {}
    for name in SEARCH[algo]:
        reports = [
            json.loads(p.read_text()) for p in sorted((out / "tune" / algo / name).glob("seed-*.json"))
        ]
        if reports:
            scores = {r["seed"]: r["selection"]["score"] for r in reports}
            table[name] = {
                "selection_scores": scores,
                "mean": round(float(np.mean(list(scores.values()))), 6),
                "late_scores": {r["seed"]: r["late_score"] for r in reports},
            }
    return table


def best_config(out: Path, algo: str) -> str | None:
    """The configuration with the highest mean selection score over the tuning seeds, the first in
    `SEARCH` among equals (None: none tuned)."""
    table = tuning_table(out, algo)
    return max(table, key=lambda name: table[name]["mean"]) if table else None


def load_oracle(out: Path, test_sets: Sequence[TestSet] | None = None) -> JobRecord:
    """The oracle through the test sets (default the shipped ones; no logs), run once, kept in oracle.json."""
    path = out / "oracle.json"
    if path.is_file():
        return JobRecord.from_dict(json.loads(path.read_text()))
    oracle = oracle_runs(test_sets=test_sets, log_dir=None)
    write_text(path, strict_json(oracle.to_dict()))
    return oracle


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
    oracle = load_oracle(out, evaluation.get("test_sets"))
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


def pool(out: Path) -> dict:
    """results.json (tuning tables, final seeds' scores pooled with the study's intervals, curves,
    wall times) and RUN.md in `out`."""
    oracle = load_oracle(out)
    results: dict[str, Any] = {
        **SETTINGS,
        "search": SEARCH,
        "tune_seeds": TUNE_SEEDS,
        "final_seeds": FINAL_SEEDS,
    }
    results["algorithms"] = {}
    for algo in SEARCH:
        finals = [json.loads(p.read_text()) for p in sorted((out / "final" / algo).glob("seed-*.json"))]
        table = tuning_table(out, algo)
        if not (finals or table):
            continue
        entry: dict[str, Any] = {"tuning": table, "best": best_config(out, algo)}
        if finals:
            records = [JobRecord.from_dict(r["evaluation"]["policy"]) for r in finals]
            entry["final"] = {
                "config": finals[0]["config"],
                "seeds": [r["seed"] for r in finals],
                "control_steps": finals[0]["control_steps"],
                "training_wall_s": [r["training_wall_s"] for r in finals],
                "env_steps_per_s": [r["env_steps_per_s"] for r in finals],
                "test_sct_mean": round(float(np.mean([np.mean(r["sct"]) for r in finals])), 6),
                "curves": {r["seed"]: r["curve"] for r in finals},
                **summarise(records, oracle, LONG_TARGET_TIME_LIMIT),
            }
        results["algorithms"][algo] = entry
    write_text(out / "results.json", strict_json(results))
    write_text(out / "RUN.md", run_md(results))
    return results


def run_md(results: dict) -> str:
    """How the results were made, and their headline numbers."""
    lines = ["# Deep baselines on omniq/TargetReaching-v1", "", "Made by `experiments/sb3_baselines.py`:", ""]
    lines += ["    export OMP_NUM_THREADS=1"]
    for algo, stage in ((a, s) for a in results["algorithms"] for s in ("tune", "final")):
        lines.append(f"    python experiments/sb3_baselines.py {stage} --algo {algo} --out OUT")
    lines += ["    python experiments/sb3_baselines.py pool --out OUT", ""]
    lines += [
        "| algorithm | configuration | seeds | control steps | test SCT (mean) | normalised IQM | "
        "generated-set SCT | training wall s (mean) | env steps/s (mean) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for algo, entry in results["algorithms"].items():
        f = entry.get("final")
        if f is None:
            lines.append(f"| {algo} | tuning only (best: {entry['best']}) | | | | | | | |")
            continue
        gen = f["generated"]["sct"]["point"] if f.get("generated") else "-"
        lines.append(
            f"| {algo} | {f['config']} | {len(f['seeds'])} | {f['control_steps']:,} | {f['test_sct_mean']:.3f} | "
            f"{f['scores']['normalised_iqm']['point']} | {gen} | {np.mean(f['training_wall_s']):.0f} | "
            f"{np.mean(f['env_steps_per_s']):.1f} |"
        )
    return "\n".join(lines) + "\n"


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
    args = parser.parse_args(argv)
    problem = check_out(args.out)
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
