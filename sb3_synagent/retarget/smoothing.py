"""Post-smoothing of retargeted motion: the Sobolev root smoother and a classical rotation filter.

Root translation: solve ``(I + alpha D2^T D2) x = rho`` (``D2`` the second difference), a
symmetric pentadiagonal system, in O(T) with a banded solver. A straight line (zero second
difference) passes unchanged. ``alpha = 1 / (16 sin^4(pi f_c / f_s))`` puts the filter's
half-gain point at the cutoff ``f_c``: its gain at frequency ``f`` is
``1 / (1 + alpha (2 sin(pi f / f_s))^4)``.

Rotations: SmoothNet (``smoothnet.py``) when trained weights are given; otherwise this module's
zero-phase Butterworth low-pass on the unwrapped hinge angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solveh_banded
from scipy.signal import butter, filtfilt


def sobolev_alpha(cutoff_hz: float, fps: float) -> float:
    """Regularisation weight whose filter has half gain at ``cutoff_hz``."""
    if not 0 < cutoff_hz < fps / 2:
        raise ValueError(f"cutoff must be in (0, {fps / 2}) Hz for {fps} fps, got {cutoff_hz}")
    return float(1.0 / (16.0 * np.sin(np.pi * cutoff_hz / fps) ** 4))


def sobolev_smooth(x: np.ndarray, alpha: float) -> np.ndarray:
    """Smooth ``x`` ``(T, ...)`` along axis 0: ``(I + alpha D2^T D2)^-1 x``."""
    x = np.asarray(x, dtype=np.float64)
    t = x.shape[0]
    if t < 3 or alpha <= 0:
        return x.copy()
    # bands of D2^T D2 from the rows (1, -2, 1) of D2, each covering frames r, r+1, r+2
    c = np.array([1.0, -2.0, 1.0])
    diag, off1, off2 = np.zeros(t), np.zeros(t - 1), np.zeros(t - 2)
    r = np.arange(t - 2)
    for a in range(3):
        np.add.at(diag, r + a, c[a] ** 2)
    for a in range(2):
        np.add.at(off1, r + a, c[a] * c[a + 1])
    off2 += c[0] * c[2]
    ab = np.zeros((3, t))  # upper form: ab[u + i - j, j] = M[i, j], u = 2
    ab[2] = 1.0 + alpha * diag
    ab[1, 1:] = alpha * off1
    ab[0, 2:] = alpha * off2
    flat = x.reshape(t, -1)
    return solveh_banded(ab, flat).reshape(x.shape)


def _zero_phase(x: np.ndarray, cutoff_hz: float, fps: float, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth low-pass of ``x`` ``(T, ...)`` along axis 0."""
    if not 0 < cutoff_hz < fps / 2:
        raise ValueError(f"cutoff must be in (0, {fps / 2}) Hz for {fps} fps, got {cutoff_hz}")
    b, a = butter(order, cutoff_hz / (fps / 2))
    pad = min(3 * max(len(a), len(b)), x.shape[0] - 1)
    if pad < 1:
        return x.copy()
    return filtfilt(b, a, x, axis=0, padlen=pad)


def lowpass_angles(angles: np.ndarray, cutoff_hz: float, fps: float, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth low-pass of hinge angles ``(T, ...)`` (unwrapped first)."""
    return _zero_phase(np.unwrap(angles, axis=0), cutoff_hz, fps, order)


@dataclass
class SmoothConfig:
    """:param root_cutoff_hz: Sobolev cutoff of the root translation
    :param angle_cutoff_hz: low-pass cutoff of the hinge angles (without SmoothNet weights)
    :param smoothnet: trained SmoothNet weights for the rotations, or None
    """

    root_cutoff_hz: float = 3.0
    angle_cutoff_hz: float = 6.0
    smoothnet: str | None = None


def lowpass_quats(quat: np.ndarray, cutoff_hz: float, fps: float) -> np.ndarray:
    """Zero-phase low-pass of unit quaternions ``(T, ..., 4)`` (signs made continuous first,
    renormalised after: fine for the small angles between neighbouring frames)."""
    q = np.array(quat, dtype=np.float64)
    for t in range(1, len(q)):
        flip = (q[t] * q[t - 1]).sum(-1, keepdims=True) < 0
        q[t] = np.where(flip, -q[t], q[t])
    out = _zero_phase(q, cutoff_hz, fps)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def smooth_motion(
    root_pos: np.ndarray,
    root_quat: np.ndarray,
    angles: np.ndarray,
    fps: float,
    config: SmoothConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smoothed root positions ``(T, ...)``, root rotations and hinge angles. The root's
    rotation is filtered with the hinge angles: joints often compensate a jittering root, and
    filtering one without the other moves the limbs."""
    root = sobolev_smooth(root_pos, sobolev_alpha(config.root_cutoff_hz, fps))
    quat = lowpass_quats(root_quat, config.angle_cutoff_hz, fps)
    if config.smoothnet:
        from sb3_synagent.retarget.smoothnet import SmoothNet

        return root, quat, SmoothNet.load(config.smoothnet).smooth(angles)
    return root, quat, lowpass_angles(angles, config.angle_cutoff_hz, fps)
