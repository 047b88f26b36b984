"""MuJoCo Warp (MJWarp) as the physics of a batch of worlds: Newton, float32, on Warp's CPU or a CUDA device.

`WarpRollout` steps N `MjData` of one model in lockstep on MJWarp and hands back what
`omniq.sim.stepping.Rollout` hands back for one world: every step's state row (column 0 the time, then
`qpos`, `qvel` and `act`), with each world's `MjData` left as stepping would leave it (its state, warm
start and last controls). So `OmniPhysics.step` and `omniq.sim.batch.step_worlds`, the task's rules,
the learners and the logs read its states as they read MuJoCo C's.

What differs from MuJoCo C: MJWarp has no PGS solver, so the model is stepped with Newton (the
shipped model's other options as they are), and its arithmetic is float32 (states come back as
float64 holding float32 values; a state written back and uploaded again is the same bits). The time
column is kept in float64 on the host, summed step by step as MuJoCo C sums it (float32 would drift
by milliseconds over an episode). models/README.md says how far the two backends drive apart.

This module imports `warp` and `mujoco_warp` (the `[warp]` extra) when first used: omniq imports and
runs without them (`omniq.sim.backends` says whether they are there).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

_KERNELS: dict[str, Any] = {}  # the two small kernels below, defined once warp is imported


def newton_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of `model` with the Newton solver (the only one of MJWarp's that this model can use)."""
    newton = copy.copy(model)
    newton.opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    return newton


def _kernels() -> dict[str, Any]:
    """The kernels that set each step's controls and record each step's state, on the device."""
    if _KERNELS:
        return _KERNELS
    import warp as wp

    @wp.kernel
    def set_ctrl(ctrl: wp.array3d(dtype=float), step: int, out: wp.array2d(dtype=float)):
        world, actuator = wp.tid()
        out[world, actuator] = ctrl[step, world, actuator]

    @wp.kernel
    def record(
        qpos: wp.array2d(dtype=float),
        qvel: wp.array2d(dtype=float),
        act: wp.array2d(dtype=float),
        step: int,
        out: wp.array3d(dtype=float),
    ):
        world, column = wp.tid()
        nq, nv = qpos.shape[1], qvel.shape[1]
        if column < nq:
            out[step, world, column] = qpos[world, column]
        elif column < nq + nv:
            out[step, world, column] = qvel[world, column - nq]
        else:
            out[step, world, column] = act[world, column - nq - nv]

    _KERNELS.update(set_ctrl=set_ctrl, record=record)
    return _KERNELS


class WarpRollout:
    """N worlds of one model (their `MjData`) stepped on MJWarp in lockstep, on `device` ("cpu" or
    "cuda"). `qpos` and `qvel` are where those sit in a state row, as in `stepping.Rollout`."""

    def __init__(self, model: mujoco.MjModel, datas: Sequence[mujoco.MjData], device: str = "cpu") -> None:
        import mujoco_warp as mjw

        from omniq.sim.backends import start_warp

        self._wp, self._mjw = start_warp(), mjw
        self.device = self._wp.get_device(device)
        self._host_model = newton_model(model)
        self._datas = list(datas)
        self.qpos = slice(1, 1 + model.nq)
        self.qvel = slice(1 + model.nq, 1 + model.nq + model.nv)
        self._width = model.nq + model.nv + model.na  # a state row without its time
        with self._wp.ScopedDevice(self.device):
            self._model = mjw.put_model(self._host_model)
            self._data = mjw.put_data(self._host_model, self._datas[0], nworld=len(self._datas))
        self._kernels = _kernels()

    @property
    def nworld(self) -> int:
        """How many worlds this rollout steps."""
        return len(self._datas)

    def run(self, which: Sequence[int], ctrl: Sequence[np.ndarray]) -> list[np.ndarray]:
        """Step worlds `which` through their controls (one (nstep, nu) array each) from their data's
        state and warm start, in lockstep; each world's data is left as stepping its own steps would
        leave it. Returns each world's states, (its nstep, 1 + nq + nv + na). The other worlds, and a
        world whose steps ended before the longest, are stepped along and their extra states dropped."""
        lengths = [len(c) for c in ctrl]
        nstep = max(lengths, default=0)
        if nstep == 0:
            return [np.empty((0, 1 + self._width)) for _ in which]
        wp, mjw, kernels, d = self._wp, self._mjw, self._kernels, self._data
        nu = self._host_model.nu
        controls = np.zeros((nstep, self.nworld, nu), dtype=np.float32)
        for index, world_ctrl in zip(which, ctrl):
            controls[: len(world_ctrl), index] = world_ctrl
            controls[len(world_ctrl) :, index] = world_ctrl[-1] if len(world_ctrl) else 0.0
        ends = {n for n in lengths if n}
        warmstarts: dict[int, np.ndarray] = {}  # after how many steps: every world's warm start
        with wp.ScopedDevice(self.device):
            self._upload()
            steps = wp.array(controls, dtype=float)
            states = wp.zeros((nstep, self.nworld, self._width), dtype=float)
            for k in range(nstep):
                wp.launch(kernels["set_ctrl"], dim=(self.nworld, nu), inputs=[steps, k, d.ctrl])
                mjw.step(self._model, d)
                wp.launch(
                    kernels["record"],
                    dim=(self.nworld, self._width),
                    inputs=[d.qpos, d.qvel, d.act, k, states],
                )
                if k + 1 in ends:
                    warmstarts[k + 1] = d.qacc_warmstart.numpy().astype(np.float64)
            rows = states.numpy().astype(np.float64)
        return [
            self._finish(index, rows[:n, index], warmstarts[n][index], world_ctrl[-1])
            if n
            else np.empty((0, 1 + self._width))
            for index, world_ctrl, n in zip(which, ctrl, lengths)
        ]

    def _upload(self) -> None:
        """Every world's state, warm start, controls and mocap bodies from its data onto the device."""
        datas, d = self._datas, self._data
        for name in ("qpos", "qvel", "act", "qacc_warmstart", "ctrl", "mocap_pos", "mocap_quat"):
            target = getattr(d, name)
            if target.size:
                target.assign(np.stack([getattr(data, name) for data in datas]).astype(np.float32))

    def _finish(
        self, index: int, rows: np.ndarray, warmstart: np.ndarray, last_ctrl: np.ndarray
    ) -> np.ndarray:
        """World `index`'s state rows with their float64 time column; its data set to the last row."""
        data, model = self._datas[index], self._host_model
        times = np.cumsum(np.concatenate([[data.time], np.full(len(rows), model.opt.timestep)]))[1:]
        last, nq, nv = rows[-1], model.nq, model.nv
        data.time = times[-1]
        data.qpos[:], data.qvel[:], data.act[:] = last[:nq], last[nq : nq + nv], last[nq + nv :]
        data.qacc_warmstart[:] = warmstart
        data.ctrl[:] = last_ctrl  # the plan's float64 value, as MuJoCo C leaves it
        return np.column_stack([times, rows])


class WarpWorld:
    """One robot's data on MJWarp, what `OmniPhysics.step` runs instead of `stepping.Rollout`: the
    device copy is made at the first `run` (a robot that only joins a batch never makes one)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, device: str = "cpu") -> None:
        self._model, self._data, self._device = model, data, device
        self._rollout: WarpRollout | None = None
        self.qpos = slice(1, 1 + model.nq)
        self.qvel = slice(1 + model.nq, 1 + model.nq + model.nv)

    def run(self, ctrl: np.ndarray) -> np.ndarray:
        """Step `len(ctrl)` steps from the data's state and warm start; every step's state row."""
        if self._rollout is None:
            self._rollout = WarpRollout(self._model, [self._data], self._device)
        return self._rollout.run([0], [ctrl])[0]


class WarpBatch(WarpRollout):
    """`omniq.sim.batch.BatchRollout` on MJWarp: the worlds (`OmniPhysics` of one model) stepped in
    one lockstep batch on the device. A world never fails here: a diverging world's state turns
    non-finite, which the batch's sanity checks report."""

    def __init__(self, worlds: Sequence[Any], device: str = "cpu") -> None:
        self.worlds = tuple(worlds)
        super().__init__(self.worlds[0].model.ptr, [w.data.ptr for w in self.worlds], device)

    def close(self) -> None:
        """Nothing to end (the device arrays go with the object)."""
