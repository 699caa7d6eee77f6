"""Compiled (numba) writers behind the observation terms, and the one pass that composes them.

Every writer fills the columns ``o : o + width`` of an ``(N, D)`` output for all ``N`` agents,
in each agent's heading frame (ground-plane origin ``(N, 3)``, heading cosine and sine
``(N,)``). :func:`compose` runs the writers named by their codes in order, after computing the
heading once: one compiled call per control step instead of one per term (each call costs a few
microseconds of argument checking, more than the arithmetic on arrays this small).
Shapes: ``K`` vectors or bodies per agent.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# term codes, in the order of observations.OBSERVATION_TERMS
(
    BODY_POS,
    BODY_ROT,
    BODY_VEL,
    BODY_ANGVEL,
    CONTACT,
    OBJECT,
    IG,
    REF_BODY_POS,
    REF_BODY_ROT,
    REF_OBJECT,
    REF_IG,
    DEV_BODY_POS,
    DEV_OBJECT,
    DEV_IG,
    TRAJECTORY,
    GOAL_POINTS,
) = range(16)


@njit(cache=True, nogil=True)
def _turn(out, i, o, x, y, z, c, s):
    """Write ``(x, y, z)`` turned by minus the heading ``(c, s)`` into ``out[i, o:o + 3]``."""
    out[i, o] = c * x + s * y
    out[i, o + 1] = c * y - s * x
    out[i, o + 2] = z


@njit(cache=True, nogil=True)
def heading(root_pos, root_quat):
    """Ground-plane origin ``(N, 3)`` and heading cosine, sine ``(N,)`` of each root."""
    n = root_pos.shape[0]
    origin = np.zeros((n, 3))
    c = np.empty(n)
    s = np.empty(n)
    for i in range(n):
        w, x, y, z = root_quat[i, 0], root_quat[i, 1], root_quat[i, 2], root_quat[i, 3]
        fx = 1.0 - 2.0 * (y * y + z * z)
        fy = 2.0 * (x * y + w * z)
        norm = max(np.sqrt(fx * fx + fy * fy), 1e-9)
        c[i], s[i] = fx / norm, fy / norm
        origin[i, 0], origin[i, 1] = root_pos[i, 0], root_pos[i, 1]
    return origin, c, s


@njit(cache=True, nogil=True)
def vectors(out, o, a, origin, c, s):
    """``3K`` columns: points ``a`` ``(N, K, 3)`` relative to each agent's origin."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            _turn(
                out,
                i,
                o + 3 * j,
                a[i, j, 0] - origin[i, 0],
                a[i, j, 1] - origin[i, 1],
                a[i, j, 2] - origin[i, 2],
                c[i],
                s[i],
            )


@njit(cache=True, nogil=True)
def shared_points(out, o, p, origin, c, s):
    """``3K`` columns: the same points ``p`` ``(K, 3)`` relative to each agent's origin."""
    for i in range(c.shape[0]):
        for j in range(p.shape[0]):
            _turn(
                out,
                i,
                o + 3 * j,
                p[j, 0] - origin[i, 0],
                p[j, 1] - origin[i, 1],
                p[j, 2] - origin[i, 2],
                c[i],
                s[i],
            )


@njit(cache=True, nogil=True)
def free(out, o, a, c, s):
    """``3K`` columns: free vectors (velocities) ``a`` ``(N, K, 3)``."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            _turn(out, i, o + 3 * j, a[i, j, 0], a[i, j, 1], a[i, j, 2], c[i], s[i])


@njit(cache=True, nogil=True)
def diff(out, o, a, b, c, s):
    """``3K`` columns: ``a - b`` (both ``(N, K, 3)``)."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            _turn(
                out,
                i,
                o + 3 * j,
                a[i, j, 0] - b[i, j, 0],
                a[i, j, 1] - b[i, j, 1],
                a[i, j, 2] - b[i, j, 2],
                c[i],
                s[i],
            )


@njit(cache=True, nogil=True)
def encoded_ig(out, o, a, c, s, decay):
    """``3K`` columns: interaction-graph vectors ``a`` ``(N, K, 3)`` encoded as
    ``v / |v| * exp(-decay |v|)``."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            x, y, z = a[i, j, 0], a[i, j, 1], a[i, j, 2]
            length = np.sqrt(x * x + y * y + z * z)
            g = np.exp(-decay * length) / max(length, 1e-9)
            _turn(out, i, o + 3 * j, x * g, y * g, z * g, c[i], s[i])


@njit(cache=True, nogil=True)
def rot6d(out, o, mats, c, s):
    """``6K`` columns: the first two columns of each rotation ``(N, K, 3, 3)`` (columns turn
    like vectors)."""
    for i in range(mats.shape[0]):
        for j in range(mats.shape[1]):
            for col in range(2):
                _turn(
                    out,
                    i,
                    o + 6 * j + 3 * col,
                    mats[i, j, 0, col],
                    mats[i, j, 1, col],
                    mats[i, j, 2, col],
                    c[i],
                    s[i],
                )


@njit(cache=True, nogil=True)
def _relative(out, i, o, target, current, c, s):
    """Columns ``o : o + 6`` of row ``i``: ``Y^T T C^T Y`` (first two columns), ``Y`` the
    heading of agent ``i``, ``T``, ``C`` ``(3, 3)``."""
    m = np.empty((3, 3))
    for r in range(3):
        for q in range(3):
            m[r, q] = (
                target[r, 0] * current[q, 0]
                + target[r, 1] * current[q, 1]
                + target[r, 2] * current[q, 2]
            )
    for col in range(2):  # column col of Y^T M Y: Y^T applied to (M Y)[:, col]
        yc0 = c if col == 0 else -s
        yc1 = s if col == 0 else c
        _turn(
            out,
            i,
            o + 3 * col,
            m[0, 0] * yc0 + m[0, 1] * yc1,
            m[1, 0] * yc0 + m[1, 1] * yc1,
            m[2, 0] * yc0 + m[2, 1] * yc1,
            c,
            s,
        )


@njit(cache=True, nogil=True)
def relative_rot6d(out, o, target, current, c, s):
    """``6K`` columns: the rotation from each current orientation to its target (both
    ``(N, K, 3, 3)``), so that the code does not change when the whole scene turns."""
    for i in range(target.shape[0]):
        for j in range(target.shape[1]):
            _relative(out, i, o + 6 * j, target[i, j], current[i, j], c[i], s[i])


@njit(cache=True, nogil=True)
def contact(out, o, touch):
    """``K`` columns: 0/1 contact indicators ``(N, K)``."""
    for i in range(touch.shape[0]):
        for j in range(touch.shape[1]):
            out[i, o + j] = touch[i, j]


@njit(cache=True, nogil=True)
def object_state(out, o, pos, mat, lin, ang, origin, c, s):
    """15 columns: the object's position, first two rotation columns, linear and angular
    velocity (``pos``, ``lin``, ``ang``: ``(3,)``, ``mat``: ``(3, 3)``)."""
    for i in range(c.shape[0]):
        _turn(
            out,
            i,
            o,
            pos[0] - origin[i, 0],
            pos[1] - origin[i, 1],
            pos[2] - origin[i, 2],
            c[i],
            s[i],
        )
        _turn(out, i, o + 3, mat[0, 0], mat[1, 0], mat[2, 0], c[i], s[i])
        _turn(out, i, o + 6, mat[0, 1], mat[1, 1], mat[2, 1], c[i], s[i])
        _turn(out, i, o + 9, lin[0], lin[1], lin[2], c[i], s[i])
        _turn(out, i, o + 12, ang[0], ang[1], ang[2], c[i], s[i])


@njit(cache=True, nogil=True)
def ref_object(out, o, next_pos, next_mat, mat, origin, c, s):
    """9 columns: the next reference object position, and the rotation to it from the current
    one."""
    for i in range(c.shape[0]):
        _turn(
            out,
            i,
            o,
            next_pos[0] - origin[i, 0],
            next_pos[1] - origin[i, 1],
            next_pos[2] - origin[i, 2],
            c[i],
            s[i],
        )
        _relative(out, i, o + 3, next_mat, mat, c[i], s[i])


@njit(cache=True, nogil=True)
def free_vector(out, o, a, b, c, s):
    """3 columns: the world vector ``a - b`` (both ``(3,)``)."""
    for i in range(c.shape[0]):
        _turn(out, i, o, a[0] - b[0], a[1] - b[1], a[2] - b[2], c[i], s[i])


@njit(cache=True, nogil=True)
def compose(
    codes,
    widths,
    out,
    pos,
    quat,
    mat,
    lin,
    ang,
    touch,
    opos,
    omat,
    olin,
    oang,
    ig,
    ref_pos,
    ref_opos,
    ref_ig,
    next_pos,
    next_mat,
    next_opos,
    next_omat,
    next_ig,
    traj,
    points,
    decay,
):
    """Fill ``out`` ``(N, sum(widths))`` with the terms ``codes`` in order."""
    origin, c, s = heading(pos[:, 0], quat[:, 0])
    o = 0
    for t in range(codes.shape[0]):
        code = codes[t]
        if code == BODY_POS:
            vectors(out, o, pos, origin, c, s)
        elif code == BODY_ROT:
            rot6d(out, o, mat, c, s)
        elif code == BODY_VEL:
            free(out, o, lin, c, s)
        elif code == BODY_ANGVEL:
            free(out, o, ang, c, s)
        elif code == CONTACT:
            contact(out, o, touch)
        elif code == OBJECT:
            object_state(out, o, opos, omat, olin, oang, origin, c, s)
        elif code == IG:
            encoded_ig(out, o, ig, c, s, decay)
        elif code == REF_BODY_POS:
            vectors(out, o, next_pos, origin, c, s)
        elif code == REF_BODY_ROT:
            relative_rot6d(out, o, next_mat, mat, c, s)
        elif code == REF_OBJECT:
            ref_object(out, o, next_opos, next_omat, omat, origin, c, s)
        elif code == REF_IG:
            encoded_ig(out, o, next_ig, c, s, decay)
        elif code == DEV_BODY_POS:
            diff(out, o, pos, ref_pos, c, s)
        elif code == DEV_OBJECT:
            free_vector(out, o, opos, ref_opos, c, s)
        elif code == DEV_IG:
            diff(out, o, ig, ref_ig, c, s)
        elif code == TRAJECTORY:
            shared_points(out, o, traj, origin, c, s)
        elif code == GOAL_POINTS:
            vectors(out, o, points, origin, c, s)
        o += widths[t]
