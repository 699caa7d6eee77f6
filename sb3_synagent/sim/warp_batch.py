"""K worlds of one scene on MuJoCo Warp: the batched physics of ``backend: "warp"``.

:class:`WarpWorlds` holds one MuJoCo Warp model of a :class:`~sb3_synagent.sim.scene.Scene`'s
MjModel and one data with ``nworld = K``: every world the same layout (the same agents, the
same object asset), each its own state. States are written per world by mask (a reset of some
worlds leaves the others' arrays as they were, bit for bit), every world steps together, and
the arrays are read as torch tensors on the Warp device without a copy (``wp.to_torch``).

C MuJoCo (:class:`~sb3_synagent.sim.scene.Scene`) stays the reference: a step here is the
scene's ``step`` (``n_substeps`` physics steps, then kinematics and com velocities of the new
state). MuJoCo Warp computes in float32, C MuJoCo in float64; a contact at exactly zero
distance (a reference foot on the floor) can be on in one and off in the other, so states are
compared against C MuJoCo started from the same float32 state
(``benchmarks/warp_physics.py`` measures how far a float32 rounding alone carries C MuJoCo).

Needs ``pip install "sb3-synagent[gpu]"`` (mujoco-warp, warp-lang); runs on Warp's CPU device
where no GPU is.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_synagent.sim.scene import Scene

MISSING = (
    "the warp backend needs MuJoCo Warp: pip install 'sb3-synagent[gpu]' (mujoco-warp and "
    "warp-lang; on a machine without a GPU it runs on Warp's CPU device)"
)


def import_warp() -> tuple[Any, Any]:
    """``(warp, mujoco_warp)``, or an ImportError saying what to install."""
    try:
        import mujoco_warp
        import warp
    except ImportError as exc:
        raise ImportError(f"{MISSING} ({exc})") from None
    # no line per kernel module loaded (hundreds, in every process)
    warp.config.log_level = max(warp.config.log_level, warp.LOG_WARNING)
    return warp, mujoco_warp


def warp_device(device: str) -> str:
    """The Warp device of a torch device string (``cpu``, ``cuda``, ``cuda:N``)."""
    if device == "cpu" or device.startswith("cuda"):
        return "cuda:0" if device == "cuda" else device
    raise ValueError(f"device {device!r}: the warp backend runs on cpu, cuda or cuda:N")


class WarpWorlds:
    """``n_worlds`` copies of ``scene``'s model in one MuJoCo Warp data.

    :param scene: the C MuJoCo scene whose model is batched (its arrays are not touched)
    :param n_worlds: K
    :param device: ``cpu``, ``cuda`` or ``cuda:N``
    :param contacts_per_world: room for contacts (and 4 constraint rows each) per world
    :param deterministic: MuJoCo Warp's deterministic contact and constraint ordering and
        reductions (a seed repeats a run on a GPU too; Warp's CPU device is serial anyway)

    The solver's iteration limits are the scene's, reached silently as C MuJoCo reaches them
    (MuJoCo Warp would print each time); every other overflow (contacts, constraint rows)
    is still reported.
    """

    def __init__(
        self,
        scene: Scene,
        n_worlds: int,
        device: str = "cpu",
        contacts_per_world: int = 128,
        deterministic: bool = True,
    ):
        import mujoco

        if n_worlds < 1:
            raise ValueError(f"n_worlds = {n_worlds}: at least one world")
        self.wp, self.mjw = import_warp()
        self.scene, self.n_worlds = scene, n_worlds
        self.device = warp_device(device)
        m = scene.model
        with self.wp.ScopedDevice(self.device):
            self.model = self.mjw.put_model(m)
            self.data = self.mjw.put_data(
                m,
                mujoco.MjData(m),
                nworld=n_worlds,
                nconmax=contacts_per_world * n_worlds,
                njmax=4 * contacts_per_world,
            )
            quiet = self.mjw.OverflowType.ITERATIONS | self.mjw.OverflowType.LS_ITERATIONS
            self.model.opt.warn_overflow = int(self.mjw.OverflowType.ALL & ~quiet)
            if deterministic:
                self.model.opt.deterministic = int(self.mjw.DeterminismType.ALL)
        self.nq, self.nv, self.nu = m.nq, m.nv, m.nu

    # -- torch views (no copies) ---------------------------------------------------------
    def tensor(self, name: str):
        """A field of the data (``qpos``, ``xpos``, ``cvel`` ...) as a torch tensor sharing
        its memory: ``(K, ...)``."""
        return self.wp.to_torch(getattr(self.data, name))

    def numpy(self, name: str) -> np.ndarray:
        """A field as a numpy copy (host)."""
        return getattr(self.data, name).numpy().copy()

    # -- state ---------------------------------------------------------------------------
    def set_state(self, worlds, qpos, qvel, ctrl=None) -> None:
        """Write ``qpos (n, nq)``, ``qvel (n, nv)`` (and ``ctrl (n, nu)``) into ``worlds``
        (indices or a ``(K,)`` bool mask): each is first reset (time, warm start, forces,
        contacts), then the forward dynamics of the new state computed (its contacts and
        constraint forces, as ``mj_forward`` after a CPU reset); the other worlds' state and
        warm start are not written (their derived arrays are recomputed from their state)."""
        import torch as th

        idx = self._indices(worlds)
        if idx.numel() == 0:
            return
        mask = th.zeros(self.n_worlds, dtype=th.bool)
        mask[idx] = True
        with self.wp.ScopedDevice(self.device):
            self.mjw.reset_data(
                self.model, self.data, reset=self.wp.from_torch(mask.to(self.device))
            )
        for name, values, width in (("qpos", qpos, self.nq), ("qvel", qvel, self.nv)):
            self._write(name, idx, values, width)
        if ctrl is not None:
            self._write("ctrl", idx, ctrl, self.nu)
        with self.wp.ScopedDevice(self.device):
            self.mjw.forward(self.model, self.data)

    def set_ctrl(self, ctrl) -> None:
        """Every world's controls ``(K, nu)``."""
        self._write("ctrl", None, ctrl, self.nu)

    def _write(self, name: str, idx, values, width: int) -> None:
        import torch as th

        target = self.tensor(name)
        values = th.as_tensor(np.asarray(values) if not th.is_tensor(values) else values)
        values = values.to(device=target.device, dtype=target.dtype)
        rows = self.n_worlds if idx is None else idx.numel()
        if tuple(values.shape) != (rows, width):
            raise ValueError(f"{name}: shape {tuple(values.shape)}, expected ({rows}, {width})")
        if idx is None:
            target.copy_(values)
        else:
            target[idx.to(target.device)] = values

    def _indices(self, worlds):
        import torch as th

        w = th.as_tensor(np.asarray(worlds) if not th.is_tensor(worlds) else worlds)
        if w.dtype == th.bool:
            if w.shape != (self.n_worlds,):
                raise ValueError(f"mask of shape {tuple(w.shape)}, expected ({self.n_worlds},)")
            w = th.nonzero(w.cpu()).flatten()
        w = w.long().flatten().cpu()
        if w.numel() and (w.min() < 0 or w.max() >= self.n_worlds):
            raise IndexError(f"world indices {w.tolist()} outside 0..{self.n_worlds - 1}")
        return w

    # -- stepping ------------------------------------------------------------------------
    def forward_kinematics(self) -> None:
        """Positions, orientations and com velocities of the current state (every world)."""
        with self.wp.ScopedDevice(self.device):
            self.mjw.kinematics(self.model, self.data)
            self.mjw.com_pos(self.model, self.data)
            self.mjw.com_vel(self.model, self.data)

    def step(self, n_substeps: int) -> None:
        """``n_substeps`` physics steps of every world, then the new state's kinematics (as
        :meth:`Scene.step <sb3_synagent.sim.scene.Scene.step>`)."""
        with self.wp.ScopedDevice(self.device):
            for _ in range(n_substeps):
                self.mjw.step(self.model, self.data)
        self.forward_kinematics()

    def unstable(self):
        """``(K,)`` bool torch tensor: worlds whose state holds a NaN or Inf."""
        import torch as th

        return ~(th.isfinite(self.tensor("qpos")).all(1) & th.isfinite(self.tensor("qvel")).all(1))
