"""No GL library until something renders (omniq.gl): a process that only simulates maps no libEGL,
libGL*, libOSMesa or Mesa's libLLVM (which crashes beside PyTorch's triton), and the first render of
the same process still gets EGL. Each case runs in a fresh interpreter: the test process itself has
rendered long before."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GL_PREFIXES = ("libEGL", "libGL", "libOSMesa", "libLLVM")

_MAPPED = textwrap.dedent(
    f"""
    import json, sys

    def gl_libraries():
        with open("/proc/self/maps") as maps:
            names = {{line.split()[-1].rsplit("/", 1)[-1] for line in maps if "/" in line}}
        return sorted(n for n in names if n.startswith({GL_PREFIXES!r}))
    """
)


def run_python(body: str, mujoco_gl: str | None, timeout: float = 180, **extra_env: str) -> dict:
    """Run `body` (after the `gl_libraries()` helper) in a fresh interpreter; its last stdout line is JSON."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    if mujoco_gl is not None:
        env["MUJOCO_GL"] = mujoco_gl
    env.update(extra_env)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    out = subprocess.run(
        [sys.executable, "-c", _MAPPED + textwrap.dedent(body)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=ROOT,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-4000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("mujoco_gl", ["egl", None])
def test_simulating_the_gym_env_loads_no_gl(mujoco_gl) -> None:
    pytest.importorskip("gymnasium")
    result = run_python(
        """
        import gymnasium, numpy as np
        import omniq.gym
        env = gymnasium.make("omniq/TargetReaching-v0", targets=[(1.0, 0.5)])
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.array([1.0, 0.0, 0.2], dtype=np.float32))
        import dm_control.mujoco, mujoco  # imported, as a user's script might: still no GL
        print(json.dumps({"gl": gl_libraries(), "steps": int(env.unwrapped.physics.data.time / 0.004)}))
        """,
        mujoco_gl,
    )
    assert result["steps"] == 375  # three 0.5 s control periods were simulated
    assert result["gl"] == []


def test_first_render_after_simulating_gets_egl() -> None:
    pytest.importorskip("gymnasium")
    result = run_python(
        """
        import gymnasium, numpy as np, os
        import omniq.gym
        env = gymnasium.make("omniq/TargetReaching-v0", targets=[(1.0, 0.5)], render_mode="rgb_array",
                             width=64, height=48)
        env.reset(seed=0)
        env.step(np.array([1.0, 0.0, 0.0]))
        before = gl_libraries()
        frame = env.render()
        from dm_control import mujoco as dm_mujoco  # dm_control's own renderer: EGL on first use too
        physics = dm_mujoco.Physics.from_xml_string(
            "<mujoco><worldbody><light pos='0 0 3'/><geom size='1'/></worldbody></mujoco>")
        dm_frame = physics.render(height=24, width=32)
        print(json.dumps({"before": before, "after": gl_libraries(), "shape": list(frame.shape),
                          "colours": len(np.unique(frame.reshape(-1, 3), axis=0)), "std": float(frame.std()),
                          "dm_std": float(dm_frame.std()), "env": os.environ["MUJOCO_GL"]}))
        """,
        "egl",
    )
    assert result["before"] == []
    assert any(name.startswith("libEGL") for name in result["after"]), result["after"]
    assert result["shape"] == [48, 64, 3]
    assert result["colours"] > 20 and result["std"] > 10  # floor, robot, sky: not a blank frame
    assert result["dm_std"] > 1
    assert result["env"] == "egl"  # the variable reads as it was set


@pytest.mark.parametrize(
    "command",
    [
        ["drive", "--seconds", "0.2", "--no-log"],
        ["train", "--method", "fuzzy", "--episodes", "1", "--continuation", "0", "--quiet", "--no-log"],
        ["evaluate", "oracle", "--test-set", "1", "--quiet", "--no-log"],
    ],
    ids=lambda c: c[0],
)
def test_commands_that_simulate_load_no_gl(command, tmp_path) -> None:
    if command[0] == "train":
        command = [*command, "--out", str(tmp_path / "policy")]
    result = run_python(
        f"""
        from omniq.cli import main
        code = main({command!r})
        print()
        print(json.dumps({{"code": code, "gl": gl_libraries()}}))
        """,
        "egl",
    )
    assert result == {"code": 0, "gl": []}


def test_snapshot_renders_after_the_check(tmp_path) -> None:
    """A command that renders loads EGL before its work (cli.common.check_gl_backend) and renders."""
    out = tmp_path / "still.png"
    result = run_python(
        f"""
        from omniq.cli import main
        code = main(["snapshot", "--out", {str(out)!r}, "--width", "64", "--height", "48"])
        print(json.dumps({{"code": code, "gl": gl_libraries()}}))
        """,
        None,
    )
    assert result["code"] == 0 and out.stat().st_size > 1000
    assert any(name.startswith("libEGL") for name in result["gl"])


def test_an_egl_that_cannot_load_fails_only_what_renders(tmp_path) -> None:
    """PyOpenGL told to use another platform: EGL cannot load. Simulating never notices; rendering
    fails with the one-line error (exit 2) before any work."""
    result = run_python(
        f"""
        import contextlib, io
        from omniq.cli import main
        drive = main(["drive", "--seconds", "0.2", "--no-log"])
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            snap = main(["snapshot", "--out", {str(tmp_path / "never.png")!r}])
        print()
        print(json.dumps({{"drive": drive, "snapshot": snap, "error": err.getvalue()}}))
        """,
        "egl",
        PYOPENGL_PLATFORM="glx",
    )
    assert result["drive"] == 0 and result["snapshot"] == 2
    assert result["error"].count("\n") == 1 and "MUJOCO_GL=egl does not load" in result["error"]
    assert not (tmp_path / "never.png").exists()


@pytest.mark.parametrize(("backend", "dm_name"), [("osmesa", "osmesa"), ("disable", "off")])
def test_other_backends_are_left_to_mujoco_and_dm_control(backend, dm_name) -> None:
    result = run_python(
        """
        import omniq, omniq.gl
        import mujoco
        from dm_control import _render
        print(json.dumps({"deferred": omniq.gl.deferred(), "dm_backend": _render.BACKEND,
                          "renderer": _render.Renderer.__module__}))
        """,
        backend,
    )
    assert result["deferred"] is False
    assert result["dm_backend"] == dm_name  # dm_control's own name for it
    assert result["renderer"] != "omniq.gl"
