"""omniq: Q-learning with fuzzified states and weighted actions on a three-omniwheel robot."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

# Offscreen rendering by default (headless machines); a user may still choose another backend.
os.environ.setdefault("MUJOCO_GL", "egl")

from omniq import gl as _gl  # noqa: E402

_gl.install()  # with egl: no GL library until the first render (omniq.gl)

from omniq.version import __version__ as __version__  # noqa: E402

if TYPE_CHECKING:
    from omniq.study.external import PolicyEvaluation


def evaluate_policy(policy: Callable[[Any], Any], env: Any = None, **options: Any) -> PolicyEvaluation:
    """Run a Gymnasium policy (a callable from `env`'s observation to its action; `env` default: the
    plain ``omniq/TargetReaching-v1``, or e.g. ``DiscreteActions(...)`` of it: a policy trained on v1 runs
    as it is) through the study's test protocol, with MCAP logs, the oracle beside it, and the study's
    scores and smoothness measures; then, as the study's final policies, through the 16 shipped
    generated test sets and, where a test set had a miss, through it again at 60 s per target.

    Returns `omniq.study.external.PolicyEvaluation`; `options` go to
    `omniq.study.external.evaluate_controller` (``label``, ``test_sets``, ``generated_sets`` (``()``:
    none), ``long_target_time_limit`` (None: no re-runs), ``log_dir``, ``seed``, ...). The task and
    robot model default to `env`'s. Needs the gym extra (``pip install -e ".[gym]"``)."""
    from omniq.gym import policy_controller
    from omniq.study.external import evaluate_controller

    if not callable(policy):
        raise TypeError(f"policy must be a callable from an observation to an action, got {policy!r}"[:200])
    controller = policy_controller(policy, env)
    if env is not None:
        base = env.unwrapped
        options.setdefault("task", base.task.config)
        options.setdefault("model", None if base.physics.xml_path is None else str(base.physics.xml_path))
    return evaluate_controller(controller, **options)


def __getattr__(name: str):
    """`omniq.make_env` without importing dm_control at `import omniq` time."""
    if name == "make_env":
        from omniq.task.env import make_env

        return make_env
    raise AttributeError(f"module 'omniq' has no attribute {name!r}")
