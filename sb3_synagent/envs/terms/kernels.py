"""Compiled (numba) loops behind the reward and termination terms, and the state read.

The terms run every control step on arrays of a few hundred numbers, where numpy spends more
time dispatching its calls than computing: one of these loops replaces ten to thirty numpy
calls. Each is a pure function of arrays; ``cache=True`` keeps the compiled code on disk and
``nogil=True`` lets other threads (another scene's physics) run meanwhile.
Shapes: ``N`` agents, ``K`` vectors or bodies.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _quat_angle(a, b):
    dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    sign = -1.0 if dot < 0 else 1.0
    chord = 0.0
    for t in range(4):
        d = a[t] - sign * b[t]
        chord += d * d
    return 4.0 * np.arcsin(min(0.5 * np.sqrt(chord), 1.0))


@njit(cache=True, nogil=True)
def body_deviations(pos, rpos, quat, rquat, lin, rlin, ang, rang, ig, rig, near_object):
    """``(N, 5)``: weighted squared position error, mean squared rotation angle, linear and
    angular velocity and interaction-graph errors, over the ``B`` bodies of each agent.

    Body positions weigh ``0.5 / B + 0.5 * softmax(-near_object * |ig_ref|)``: the bodies
    nearest the object count most."""
    n, b = pos.shape[0], pos.shape[1]
    out = np.zeros((n, 5))
    near = np.empty(b)
    for i in range(n):
        # softmax(-k d) computed as exp(-k (d - min d)): the same weights, and the largest
        # is exp(0) = 1, so the sum never underflows to 0 however far the bodies are
        dmin = np.inf
        for j in range(b):
            near[j] = np.sqrt(rig[i, j, 0] ** 2 + rig[i, j, 1] ** 2 + rig[i, j, 2] ** 2)
            dmin = min(dmin, near[j])
        total = 0.0
        for j in range(b):
            near[j] = np.exp(-near_object * (near[j] - dmin))
            total += near[j]
        for j in range(b):
            w = 0.5 / b + 0.5 * near[j] / total
            e = v = a = g = 0.0
            for t in range(3):
                e += (pos[i, j, t] - rpos[i, j, t]) ** 2
                v += (lin[i, j, t] - rlin[i, j, t]) ** 2
                a += (ang[i, j, t] - rang[i, j, t]) ** 2
                g += (ig[i, j, t] - rig[i, j, t]) ** 2
            out[i, 0] += w * e
            out[i, 1] += _quat_angle(quat[i, j], rquat[i, j]) ** 2 / b
            out[i, 2] += v / b
            out[i, 3] += a / b
            out[i, 4] += g / b
    return out


@njit(cache=True, nogil=True)
def object_deviations(pos, rpos, quat, rquat, lin, rlin, ang, rang):
    """``(4,)``: squared object position, rotation angle, linear and angular velocity errors."""
    out = np.zeros(4)
    for t in range(3):
        out[0] += (pos[t] - rpos[t]) ** 2
        out[2] += (lin[t] - rlin[t]) ** 2
        out[3] += (ang[t] - rang[t]) ** 2
    out[1] = _quat_angle(quat, rquat) ** 2
    return out


@njit(cache=True, nogil=True)
def gather_bodies(ids, root_of, xpos, xquat, xmat, cvel, subtree_com):
    """Per-agent body arrays out of MuJoCo's: positions ``(N, B, 3)``, quaternions
    ``(N, B, 4)``, rotation matrices ``(N, B, 3, 3)``, linear and angular velocities of the body
    origins ``(N, B, 3)`` (``cvel``'s linear part is taken at the tree's subtree centre of mass
    and moved to the origin)."""
    n, b = ids.shape
    pos = np.empty((n, b, 3))
    quat = np.empty((n, b, 4))
    mat = np.empty((n, b, 3, 3))
    lin = np.empty((n, b, 3))
    ang = np.empty((n, b, 3))
    for i in range(n):
        for j in range(b):
            k = ids[i, j]
            r = root_of[i, j]
            for t in range(3):
                pos[i, j, t] = xpos[k, t]
                ang[i, j, t] = cvel[k, t]
            for t in range(4):
                quat[i, j, t] = xquat[k, t]
            for t in range(9):
                mat[i, j, t // 3, t % 3] = xmat[k, t]
            rx = xpos[k, 0] - subtree_com[r, 0]
            ry = xpos[k, 1] - subtree_com[r, 1]
            rz = xpos[k, 2] - subtree_com[r, 2]
            wx, wy, wz = cvel[k, 0], cvel[k, 1], cvel[k, 2]
            lin[i, j, 0] = cvel[k, 3] + wy * rz - wz * ry
            lin[i, j, 1] = cvel[k, 4] + wz * rx - wx * rz
            lin[i, j, 2] = cvel[k, 5] + wx * ry - wy * rx
    return pos, quat, mat, lin, ang


@njit(cache=True, nogil=True)
def contact_mismatch(labels, contact):
    """``(N,)`` mean of ``|[label == +1] - contact|`` over the bodies labelled +1 or -1."""
    n, b = labels.shape
    out = np.zeros(n)
    for i in range(n):
        care = 0
        miss = 0.0
        for j in range(b):
            if labels[i, j] != 0:
                care += 1
                want = 1.0 if labels[i, j] == 1 else 0.0
                miss += abs(want - contact[i, j])
        out[i] = miss / max(care, 1)
    return out


@njit(cache=True, nogil=True)
def effort(joint_vel, forces):
    """``(N,)`` mean absolute hinge velocity and ``(N,)`` largest contact force."""
    n = joint_vel.shape[0]
    mean = np.zeros(n)
    peak = np.zeros(n)
    for i in range(n):
        for j in range(joint_vel.shape[1]):
            mean[i] += abs(joint_vel[i, j])
        mean[i] /= joint_vel.shape[1]
        peak[i] = forces[i].max()
    return mean, peak


@njit(cache=True, nogil=True)
def mean_distance(a, b):
    """``(N,)`` mean over bodies of ``|a - b|`` for ``(N, B, 3)`` arrays."""
    n, m = a.shape[0], a.shape[1]
    out = np.zeros(n)
    for i in range(n):
        for j in range(m):
            out[i] += np.sqrt(
                (a[i, j, 0] - b[i, j, 0]) ** 2
                + (a[i, j, 1] - b[i, j, 1]) ** 2
                + (a[i, j, 2] - b[i, j, 2]) ** 2
            )
        out[i] /= m
    return out


@njit(cache=True, nogil=True)
def imitation_reward(
    pos,
    rpos,
    quat,
    rquat,
    lin,
    rlin,
    ang,
    rang,
    ig,
    rig,
    opos,
    ropos,
    oquat,
    roquat,
    olin,
    rolin,
    oang,
    roang,
    labels,
    contact,
    joint_vel,
    forces,
    lam,
    near_object,
    w_contact,
    w_joint_vel,
    w_force,
):
    """All of the imitation reward in one pass: ``(N, 12)`` rows of ``[imitation, contact,
    energy, D_body_pos, D_body_rot, D_body_vel, D_body_angvel, D_object_pos, D_object_rot,
    D_object_vel, D_object_angvel, D_ig]`` (``lam``: the nine deviation weights in that order).
    The reward is the product of the first three columns."""
    body = body_deviations(pos, rpos, quat, rquat, lin, rlin, ang, rang, ig, rig, near_object)
    obj = object_deviations(opos, ropos, oquat, roquat, olin, rolin, oang, roang)
    miss = contact_mismatch(labels, contact)
    mean_v, peak_f = effort(joint_vel, forces)
    n = pos.shape[0]
    out = np.empty((n, 12))
    for i in range(n):
        dev = (
            body[i, 0],
            body[i, 1],
            body[i, 2],
            body[i, 3],
            obj[0],
            obj[1],
            obj[2],
            obj[3],
            body[i, 4],
        )
        total = 0.0
        for k in range(9):
            out[i, 3 + k] = dev[k]
            total += lam[k] * dev[k]
        out[i, 0] = np.exp(-total)
        out[i, 1] = np.exp(-w_contact * miss[i])
        out[i, 2] = np.exp(-w_joint_vel * mean_v[i] - w_force * peak_f[i])
    return out


@njit(cache=True, nogil=True)
def first_termination(
    root_z,
    root_min,
    opos,
    ropos,
    object_limit,
    pos,
    rpos,
    body_limit,
    hand_labels,
    hand_contact,
    counter,
    hand_limit,
    imitation,
):
    """The first rule that fires: 0 none, 1 root height, 2 object error, 3 body error, 4 hand
    contact (imitation task only for 3 and 4). Updates the hand-mismatch ``counter`` in place."""
    n = root_z.shape[0]
    code = 0
    for i in range(n):
        if root_z[i] < root_min:
            code = 1
            break
    if code == 0:
        d = np.sqrt(
            (opos[0] - ropos[0]) ** 2 + (opos[1] - ropos[1]) ** 2 + (opos[2] - ropos[2]) ** 2
        )
        if d > object_limit:
            code = 2
    if not imitation:
        return code
    if code == 0:
        err = mean_distance(pos, rpos)
        for i in range(n):
            if err[i] > body_limit:
                code = 3
                break
    for i in range(n):  # the counter runs every step, whatever fired
        missing = False
        for j in range(hand_labels.shape[1]):
            if hand_labels[i, j] == 1 and hand_contact[i, j] < 0.5:
                missing = True
        counter[i] = counter[i] + 1 if missing else 0
        if code == 0 and counter[i] > hand_limit:
            code = 4
    return code
