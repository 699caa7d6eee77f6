import numpy as np
import pytest

from sb3_synagent.retarget.smoothing import lowpass_angles, sobolev_alpha, sobolev_smooth


def test_alpha_from_cutoff_is_the_documented_value():
    assert sobolev_alpha(3.0, 30.0) == pytest.approx(1 / (16 * np.sin(np.pi / 10) ** 4))
    assert sobolev_alpha(3.0, 30.0) == pytest.approx(6.85, abs=0.01)
    with pytest.raises(ValueError, match="cutoff"):
        sobolev_alpha(20.0, 30.0)


def test_a_straight_line_passes_through_unchanged():
    t = np.arange(200)[:, None]
    line = np.hstack([0.01 * t + 1.0, -0.03 * t, 0.9 + 0 * t])
    np.testing.assert_allclose(sobolev_smooth(line, 50.0), line, atol=1e-9)


def test_banded_solve_equals_the_dense_system():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(40, 3))
    d2 = np.diff(np.eye(40), 2, axis=0)
    dense = np.linalg.solve(np.eye(40) + 7.0 * d2.T @ d2, x)
    np.testing.assert_allclose(sobolev_smooth(x, 7.0), dense, atol=1e-10)


def _high_band_energy(x, fps, above_hz):
    spec = np.abs(np.fft.rfft(x - x.mean(0), axis=0)) ** 2
    freq = np.fft.rfftfreq(len(x), 1 / fps)
    return spec[freq > above_hz].sum()


def test_a_noisy_line_loses_most_of_its_high_frequency_energy():
    rng = np.random.default_rng(1)
    t = np.arange(300)[:, None] / 30.0
    line = np.hstack([0.5 * t, 0.2 * t])
    noise = rng.normal(scale=0.01, size=line.shape)
    out = sobolev_smooth(line + noise, sobolev_alpha(3.0, 30.0))
    before = _high_band_energy(noise, 30.0, 6.0)
    after = _high_band_energy(out - line, 30.0, 6.0)
    assert after < 0.1 * before  # at least 90 % of the energy above 2x the cutoff is gone
    assert np.abs(out - line).mean() < np.abs(noise).mean()


def test_lowpass_keeps_slow_angles_and_survives_wrapping():
    t = np.arange(120) / 30.0
    slow = np.stack([np.pi - 0.05 + 0.02 * t, 0.3 * np.sin(t)], 1)
    wrapped = (slow + np.pi) % (2 * np.pi) - np.pi  # crosses +-pi
    out = lowpass_angles(wrapped, 4.0, 30.0)
    np.testing.assert_allclose(np.unwrap(out, axis=0)[10:-10], slow[10:-10], atol=1e-3)
