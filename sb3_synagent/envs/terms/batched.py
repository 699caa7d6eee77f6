"""The observation, reward and termination terms as batched torch, for K worlds at once.

One implementation per term beside the numba one (:mod:`~sb3_synagent.envs.terms.obs_kernels`,
:mod:`~sb3_synagent.envs.terms.kernels`), the same names and the same maths, on tensors with a
leading world axis ``K`` (agents ``N``, bodies ``B``), on whatever device they live on (the
MuJoCo Warp arrays of ``backend: "warp"`` seen through ``wp.to_torch``). The tests compare
every term by name against the numba one on the same states.

A context is a dict of tensors named as :class:`~sb3_synagent.envs.terms.observations.
ObsContext`'s fields (``body_mat`` ... given, never computed here), each with the ``K`` axis.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import torch as th

from sb3_synagent.envs.terms.observations import IG_DECAY, OBSERVATION_TERMS

Tensor = th.Tensor
Context = Mapping[str, Tensor]


# -- the agent's heading frame -------------------------------------------------------------
def heading(root_pos: Tensor, root_quat: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Ground-plane origins ``(K, N, 3)`` and heading cosines, sines ``(K, N)``."""
    w, x, y, z = root_quat.unbind(-1)
    fx, fy = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z)
    norm = th.sqrt(fx * fx + fy * fy).clamp_min(1e-9)
    origin = th.zeros_like(root_pos)
    origin[..., :2] = root_pos[..., :2]
    return origin, fx / norm, fy / norm


def turn(v: Tensor, c: Tensor, s: Tensor) -> Tensor:
    """Vectors ``(K, N, ..., 3)`` turned by minus each agent's heading (``c``, ``s``:
    ``(K, N)``)."""
    shape = c.shape + (1,) * (v.dim() - c.dim() - 1)
    c, s = c.reshape(shape), s.reshape(shape)
    x, y, z = v.unbind(-1)
    return th.stack((c * x + s * y, c * y - s * x, z), -1)


def _flat(v: Tensor, k: int, n: int) -> Tensor:
    return v.reshape(k, n, -1)


def _rot6d(mats: Tensor, c: Tensor, s: Tensor) -> Tensor:
    """``(K, N, M, 3, 3)`` -> ``(K, N, M, 6)``: the first two columns, turned."""
    cols = mats[..., :2].transpose(-1, -2)  # (K, N, M, 2, 3): column vectors
    return turn(cols, c, s).flatten(-2)


def _relative(target: Tensor, current: Tensor, c: Tensor, s: Tensor) -> Tensor:
    """``Y^T (T C^T) Y``'s first two columns, ``(K, N, M, 6)`` for ``(K, N, M, 3, 3)``."""
    m = target @ current.transpose(-1, -2)
    shape = c.shape + (1,) * (m.dim() - c.dim() - 2)
    cc, ss = c.reshape(shape), s.reshape(shape)
    col0 = m[..., 0] * cc[..., None] + m[..., 1] * ss[..., None]
    col1 = -m[..., 0] * ss[..., None] + m[..., 1] * cc[..., None]
    return th.cat((turn(col0, c, s), turn(col1, c, s)), -1)


def _encoded(v: Tensor, c: Tensor, s: Tensor, decay: float = IG_DECAY) -> Tensor:
    length = th.linalg.vector_norm(v, dim=-1, keepdim=True)
    return turn(v * th.exp(-decay * length) / length.clamp_min(1e-9), c, s)


def _agents(v: Tensor, n: int) -> Tensor:
    """A per-world ``(K, ...)`` array seen by each of ``n`` agents: ``(K, N, ...)``."""
    return v.unsqueeze(1).expand(v.shape[0], n, *v.shape[1:])


# -- the observation terms (each -> (K, N, width)) --------------------------------------------
def _terms() -> dict[str, Callable[[Context, tuple[Tensor, Tensor, Tensor]], Tensor]]:
    def body_pos(x, h):
        o, c, s = h
        return turn(x["body_pos"] - o[:, :, None], c, s)

    def obj(x, h):
        o, c, s = h
        n = c.shape[1]
        mat = _agents(x["object_mat"], n)
        parts = (
            turn(_agents(x["object_pos"], n) - o, c, s),
            turn(mat[..., 0], c, s),
            turn(mat[..., 1], c, s),
            turn(_agents(x["object_linvel"], n), c, s),
            turn(_agents(x["object_angvel"], n), c, s),
        )
        return th.cat(parts, -1)

    def ref_object(x, h):
        o, c, s = h
        n = c.shape[1]
        pos = turn(_agents(x["next_object_pos"], n) - o, c, s)
        nxt, cur = _agents(x["next_object_mat"], n), _agents(x["object_mat"], n)
        return th.cat((pos, _relative(nxt[:, :, None], cur[:, :, None], c, s)[:, :, 0]), -1)

    def trajectory(x, h):
        o, c, s = h
        pts = _agents(x["traj"], c.shape[1])  # (K, N, T, 3)
        return turn(pts - o[:, :, None], c, s)

    def dev_object(x, h):
        _, c, s = h
        return turn(_agents(x["object_pos"] - x["ref_object_pos"], c.shape[1]), c, s)

    return {
        "body_pos": body_pos,
        "body_rot": lambda x, h: _rot6d(x["body_mat"], h[1], h[2]),
        "body_vel": lambda x, h: turn(x["body_linvel"], h[1], h[2]),
        "body_angvel": lambda x, h: turn(x["body_angvel"], h[1], h[2]),
        "contact": lambda x, h: x["contact"],
        "object": obj,
        "ig": lambda x, h: _encoded(x["ig"], h[1], h[2]),
        "ref_body_pos": lambda x, h: turn(x["next_body_pos"] - h[0][:, :, None], h[1], h[2]),
        "ref_body_rot": lambda x, h: _relative(x["next_body_mat"], x["body_mat"], h[1], h[2]),
        "ref_object": ref_object,
        "ref_ig": lambda x, h: _encoded(x["next_ig"], h[1], h[2]),
        "dev_body_pos": lambda x, h: turn(x["body_pos"] - x["ref_body_pos"], h[1], h[2]),
        "dev_object": dev_object,
        "dev_ig": lambda x, h: turn(x["ig"] - x["ref_ig"], h[1], h[2]),
        "trajectory": trajectory,
        "goal_points": lambda x, h: turn(x["goal_points"] - h[0][:, :, None], h[1], h[2]),
    }


TERMS = _terms()
assert set(TERMS) == set(OBSERVATION_TERMS), "a batched writer per observation term"


def term(ctx: Context, name: str) -> Tensor:
    """One term, ``(K, N, width)``."""
    h = heading(ctx["body_pos"][:, :, 0], ctx["body_quat"][:, :, 0])
    k, n = h[1].shape
    return _flat(TERMS[name](ctx, h), k, n)


def compose(ctx: Context, names: Sequence[str]) -> Tensor:
    """``(K, N, D)``: the named terms side by side, as the numba ``compose``."""
    unknown = [n for n in names if n not in TERMS]
    if unknown:
        raise KeyError(f"unknown observation term '{unknown[0]}'; known: {', '.join(TERMS)}")
    h = heading(ctx["body_pos"][:, :, 0], ctx["body_quat"][:, :, 0])
    k, n = h[1].shape
    return th.cat([_flat(TERMS[name](ctx, h), k, n) for name in names], -1)


# -- the interaction graph -----------------------------------------------------------------
def gaps(body_pos: Tensor, opos: Tensor, omat: Tensor, points: Tensor, chunk: int = 4096):
    """World vectors ``(K, N, B, 3)`` from each body to its nearest object-surface point (the
    points ``(P, 3)`` in the object frame) and their lengths ``(K, N, B)``: exact, by brute
    force over the points (``chunk`` queries at a time)."""
    k, n, b, _ = body_pos.shape
    rel = ((body_pos - opos[:, None, None]).reshape(k, n * b, 3)) @ omat  # object frame
    flat = rel.reshape(-1, 3)
    out = th.empty_like(flat)
    for start in range(0, flat.shape[0], chunk):
        q = flat[start : start + chunk]
        idx = th.cdist(q, points).argmin(-1)
        out[start : start + chunk] = points[idx] - q
    local = out.reshape(k, n * b, 3)
    vec = (local @ omat.transpose(-1, -2)).reshape(k, n, b, 3)
    return vec, th.linalg.vector_norm(vec, dim=-1)


# -- rewards and terminations ----------------------------------------------------------------
def quat_angle(a: Tensor, b: Tensor) -> Tensor:
    """Angles between unit quaternions ``(..., 4)`` (either sign of ``b``)."""
    sign = th.where((a * b).sum(-1, keepdim=True) < 0, -1.0, 1.0)
    chord = th.linalg.vector_norm(a - sign * b, dim=-1)
    return 4.0 * th.arcsin((0.5 * chord).clamp(max=1.0))


def imitation_reward(ctx: Context, ref: Context, labels, contact, joint_vel, forces, weights):
    """``(K, N, 12)`` as the numba ``imitation_reward``: imitation, contact and energy
    factors, then the nine deviations. ``ref``: the reference at the current step
    (``body_pos`` ... ``object_angvel``, ``ig``); ``weights``: ``lam`` ``(9,)``,
    ``near_object``, ``contact``, ``joint_vel``, ``force``."""
    b = ctx["body_pos"].shape[2]
    d = th.linalg.vector_norm(ref["ig"], dim=-1)
    near = th.softmax(-weights["near_object"] * d, -1)
    w = 0.5 / b + 0.5 * near
    sq = lambda a, r: ((ctx[a] - ref[r]) ** 2).sum(-1)  # noqa: E731
    body = th.stack(
        (
            (w * sq("body_pos", "body_pos")).sum(-1),
            (quat_angle(ctx["body_quat"], ref["body_quat"]) ** 2).mean(-1),
            sq("body_linvel", "body_linvel").mean(-1),
            sq("body_angvel", "body_angvel").mean(-1),
            sq("ig", "ig").mean(-1),
        ),
        -1,
    )
    obj = th.stack(
        (
            sq("object_pos", "object_pos"),
            quat_angle(ctx["object_quat"], ref["object_quat"]) ** 2,
            sq("object_linvel", "object_linvel"),
            sq("object_angvel", "object_angvel"),
        ),
        -1,
    )
    n = body.shape[1]
    dev = th.cat((body[..., :4], _agents(obj, n), body[..., 4:]), -1)
    care = labels != 0
    miss = ((labels == 1).to(contact.dtype) - contact).abs() * care
    miss = miss.sum(-1) / care.sum(-1).clamp_min(1)
    energy = -weights["joint_vel"] * joint_vel.abs().mean(-1) - weights["force"] * forces.amax(-1)
    factors = th.stack(
        (
            th.exp(-(dev * weights["lam"]).sum(-1)),
            th.exp(-weights["contact"] * miss),
            th.exp(energy),
        ),
        -1,
    )
    return th.cat((factors, dev), -1)


def first_termination(
    root_z, root_min, opos, ropos, object_limit, pos, rpos, body_limit,
    hand_labels, hand_contact, counter, hand_limit, imitation: bool,
):  # fmt: skip
    """``(K,)`` codes as the numba ``first_termination`` (0 none, 1 root height, 2 object
    error, 3 body error, 4 hand contact); returns ``(codes, counter)``, the hand-mismatch
    counter ``(K, N)`` advanced."""
    low = (root_z < root_min).any(-1)
    far = th.linalg.vector_norm(opos - ropos, dim=-1) > object_limit
    code = th.where(low, 1, th.where(far, 2, 0))
    if not imitation:
        return code, counter
    off = (th.linalg.vector_norm(pos - rpos, dim=-1).mean(-1) > body_limit).any(-1)
    code = th.where(code == 0, th.where(off, 3, 0), code)
    missing = ((hand_labels == 1) & (hand_contact < 0.5)).any(-1)
    counter = th.where(missing, counter + 1, th.zeros_like(counter))
    code = th.where((code == 0) & (counter > hand_limit).any(-1), 4, code)
    return code, counter
