"""Shape fitting: the bridge body's shape (and frame alignment) that matches a skeleton.

``fit_shape`` matches zero-pose joint positions (the paper's T-pose objective); it takes our
own humanoid of any shape, any MJCF whose body names match ours, or raw positions.
``fit_motion_shape`` finds a MoCap subject's shape from its posed joint positions and body
rotations over many frames, so source and target both live on the bridge body.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.body.shape import SHAPE_DIM
from sb3_synagent.body.skeleton import BODY_NAMES
from sb3_synagent.retarget.bridge import DTYPE, BridgeBody, axis_angle

BETA_LIMIT = 5.0


@dataclass
class ShapeFit:
    """Result of a fit.

    :param names: the bodies fitted
    :param beta: ``(10,)`` shape vector
    :param align: ``(B, 3, 3)`` frame alignment (identity when not fitted)
    :param residual: ``(B,)`` joint position error after the fit, metres (mean over frames for
        a motion fit)
    """

    names: tuple[str, ...]
    beta: np.ndarray
    align: np.ndarray
    residual: np.ndarray

    @property
    def mean_residual(self) -> float:
        return float(self.residual[1:].mean())

    def table(self) -> str:
        rows = [f"{n:<12} {100 * r:6.2f} cm" for n, r in zip(self.names, self.residual)]
        return "\n".join(
            rows + [f"{'mean':<12} {100 * self.mean_residual:6.2f} cm (non-root joints)"]
        )


def mjcf_tpose(
    path: str | Path, names: tuple[str, ...] | None = None
) -> tuple[tuple[str, ...], np.ndarray]:
    """Zero-pose joint (body origin) positions of an MJCF humanoid, root at the origin, for
    the bodies it shares with ours (``names`` restricts them)."""
    import mujoco

    path = Path(path)
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:
        raise ValueError(f"{path}: not a loadable MJCF model ({exc})") from exc
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    have = {model.body(i).name for i in range(model.nbody)}
    wanted = names or tuple(n for n in BODY_NAMES if n in have)
    missing = [n for n in wanted if n not in have]
    if missing or not wanted or wanted[0] != "Pelvis":
        raise ValueError(
            f"{path}: body '{(missing or ['Pelvis'])[0]}' not found; the model's "
            f"body names must match ours ({', '.join(BODY_NAMES[:4])}, ...)"
        )
    pos = np.array([data.xpos[model.body(n).id] for n in wanted])
    return wanted, pos - pos[0]


def humanoid_tpose(
    beta: np.ndarray | None = None, hands: str = "full"
) -> tuple[tuple[str, ...], np.ndarray]:
    """Zero-pose joint positions of our own humanoid with shape ``beta``."""
    skel = Skeleton.from_shape(beta, hands)  # type: ignore[arg-type]
    return skel.names, skel.tpose_positions()


def _prior(beta: torch.Tensor, rv: torch.Tensor | None, w_beta: float, w_align: float):
    excess = torch.relu(beta.abs() - BETA_LIMIT)
    loss = w_beta * (beta**2).sum() + 1e3 * (excess**2).sum()
    if rv is not None:
        loss = loss + w_align * (rv**2).sum()
    return loss


def _minimize(params: list[torch.Tensor], loss_fn, iters: int) -> None:
    opt = torch.optim.LBFGS(
        params,
        max_iter=iters,
        tolerance_grad=1e-12,
        tolerance_change=1e-14,
        line_search_fn="strong_wolfe",
    )

    def closure():
        opt.zero_grad()
        loss = loss_fn()
        loss.backward()
        return loss

    opt.step(closure)


def fit_shape(
    names: tuple[str, ...],
    target: np.ndarray,
    align: bool = True,
    iters: int = 500,
    w_beta: float = 1e-8,
    w_align: float = 1e-4,
) -> ShapeFit:
    """Bridge shape whose zero-pose joints match ``target`` ``(B, 3)`` (root at the origin).

    :param align: also fit the per-body frame alignment (needed for skeletons made elsewhere;
        our own humanoid fits exactly without it)
    """
    target = np.asarray(target, dtype=np.float64)
    if target.shape != (len(names), 3) or not np.isfinite(target).all():
        raise ValueError(
            f"target joints must be a finite ({len(names)}, 3) array, got {target.shape}"
        )
    body = BridgeBody(names)
    tgt = torch.tensor(target - target[0], dtype=DTYPE)
    beta = torch.zeros(SHAPE_DIM, dtype=DTYPE, requires_grad=True)
    rv = torch.zeros(len(names), 3, dtype=DTYPE, requires_grad=True) if align else None
    params = [beta] + ([rv] if rv is not None else [])

    def loss_fn():
        al = axis_angle(rv) if rv is not None else None
        return ((body.tpose(beta, al) - tgt) ** 2).sum() + _prior(beta, rv, w_beta, w_align)

    _minimize(params, loss_fn, iters)
    with torch.no_grad():
        al = (
            axis_angle(rv) if rv is not None else torch.eye(3, dtype=DTYPE).expand(len(names), 3, 3)
        )
        residual = (body.tpose(beta, al) - tgt).norm(dim=-1).numpy()
    return ShapeFit(
        tuple(names), beta.detach().numpy().copy(), al.detach().numpy().copy(), residual
    )


def fit_motion_shape(
    names: tuple[str, ...],
    body_pos: np.ndarray,
    body_rot: np.ndarray,
    align: bool = True,
    frames: int = 64,
    iters: int = 300,
    w_beta: float = 1e-8,
    w_align: float = 1e-4,
) -> ShapeFit:
    """A MoCap subject's bridge shape from posed joints ``(T, B, 3)`` and world rotations
    ``(T, B, 3, 3)`` (up to ``frames`` evenly spaced frames are used)."""
    body_pos = np.asarray(body_pos, dtype=np.float64)
    if body_pos.ndim != 3 or body_pos.shape[1:] != (len(names), 3):
        raise ValueError(f"body positions must be (T, {len(names)}, 3), got {body_pos.shape}")
    pick = np.unique(np.linspace(0, len(body_pos) - 1, min(frames, len(body_pos))).astype(int))
    body = BridgeBody(names)
    pos = torch.tensor(body_pos[pick], dtype=DTYPE)
    rot = torch.tensor(np.asarray(body_rot, dtype=np.float64)[pick], dtype=DTYPE)
    local = rot[:, body.parents[1:]].transpose(-1, -2) @ rot[:, 1:]
    beta = torch.zeros(SHAPE_DIM, dtype=DTYPE, requires_grad=True)
    rv = torch.zeros(len(names), 3, dtype=DTYPE, requires_grad=True) if align else None
    params = [beta] + ([rv] if rv is not None else [])

    def fk(al):
        return body.forward(pos[:, 0], rot[:, 0], local, beta, al)[0]

    def loss_fn():
        al = axis_angle(rv) if rv is not None else None
        return ((fk(al) - pos) ** 2).sum() / len(pick) + _prior(beta, rv, w_beta, w_align)

    _minimize(params, loss_fn, iters)
    with torch.no_grad():
        al = (
            axis_angle(rv) if rv is not None else torch.eye(3, dtype=DTYPE).expand(len(names), 3, 3)
        )
        residual = (fk(al) - pos).norm(dim=-1).mean(0).numpy()
    return ShapeFit(
        tuple(names), beta.detach().numpy().copy(), al.detach().numpy().copy(), residual
    )
