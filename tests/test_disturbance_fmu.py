"""Disturbance.fmu standalone: the paper's disturbance, parameterised amplitudes/frequencies/phases, noise."""

import math

import numpy as np
import pytest

AXES = ["u", "v", "w", "p", "q", "r"]
PAPER = {"u": (10, 0.6), "v": (9, 0.5), "w": (3, 0.4), "p": (4, 0.45), "q": (2, 0.3), "r": (6, 0.1)}


def record(dist, h, n):
    names = [f"tau_d_{a}" for a in AXES]
    rows = [dist.get(names)]
    for _ in range(n):
        dist.step(h)
        rows.append(dist.get(names))
    return np.arange(n + 1) * h, np.array(rows)


def fit_sinusoid(t, y, omega):
    """Least-squares amplitude and phase of y ~ A sin(omega t + phase) + c."""
    basis = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (a, b, c), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return math.hypot(a, b), math.atan2(b, a), c


def test_default_is_the_papers_disturbance(fmu):
    dist = fmu("Disturbance", "disturbance")
    dist.initialize()
    t, rows = record(dist, 0.1, 1000)
    expected = np.column_stack([PAPER[a][0] * np.sin(PAPER[a][1] * t) for a in AXES])
    np.testing.assert_allclose(rows, expected, atol=1e-12)


def test_amplitudes_frequencies_phases_and_bias_are_parameters(fmu):
    dist = fmu("Disturbance", "disturbance")
    chosen = {a: (1.0 + j, 0.2 + 0.15 * j, -1.0 + 0.4 * j, 0.5 * j) for j, a in enumerate(AXES)}
    params = {}
    for a, (amp, om, ph, bias) in chosen.items():
        params |= {f"amplitude_{a}": amp, f"omega_{a}": om, f"phase_{a}": ph, f"bias_{a}": bias}
    dist.initialize(params)
    t, rows = record(dist, 0.05, 4000)  # 200 s
    for j, a in enumerate(AXES):
        amp, om, ph, bias = chosen[a]
        fitted_amp, fitted_phase, fitted_bias = fit_sinusoid(t, rows[:, j], om)
        assert fitted_amp == pytest.approx(amp, rel=1e-9)
        assert fitted_phase == pytest.approx(ph, abs=1e-9)
        assert fitted_bias == pytest.approx(bias, abs=1e-9)
        # The frequency is where the spectrum peaks.
        spectrum = np.abs(np.fft.rfft((rows[:, j] - bias) * np.hanning(len(t))))
        peak = 2 * math.pi * np.fft.rfftfreq(len(t), 0.05)[np.argmax(spectrum)]
        assert peak == pytest.approx(om, abs=2 * math.pi / 200)


def test_band_limited_noise_has_the_set_rms_and_is_reproducible_by_seed(fmu):
    def noise(seed, instance):
        dist = fmu("Disturbance", instance)
        off = {f"amplitude_{a}": 0.0 for a in AXES}
        dist.initialize(off | {"noise_rms_u": 2.0, "noise_rms_r": 0.5, "noise_bandwidth": 2.0, "seed": seed})
        return record(dist, 0.05, 40000)[1]  # 2000 s

    a, b, c = noise(3, "a"), noise(3, "b"), noise(4, "c")
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0.5
    assert np.sqrt(np.mean(a[:, 0] ** 2)) == pytest.approx(2.0, rel=0.15)
    assert np.sqrt(np.mean(a[:, 5] ** 2)) == pytest.approx(0.5, rel=0.15)
    assert np.all(a[:, 1:5] == 0.0)
    # Band-limited: no power above the bandwidth (2 rad/s).
    spectrum = np.abs(np.fft.rfft(a[:, 0] * np.hanning(len(a)))) ** 2
    omega = 2 * math.pi * np.fft.rfftfreq(len(a), 0.05)
    assert spectrum[omega > 2.2].sum() < 1e-6 * spectrum.sum()


def test_splitmix64_matches_the_published_reference_sequence():
    # Published reference outputs of SplitMix64 seeded with 1234567 (Rosetta Code, "Pseudo-random
    # numbers/Splitmix64"; Vigna's splitmix64.c), as raw 64-bit integers.
    from auv_core.disturbance import splitmix64_uniforms

    expected = [6457827717110365317, 3203168211198807973, 9817491932198370423, 4593380528125082431]
    assert splitmix64_uniforms(1234567, 4) == [(z >> 11) / 2.0**53 for z in expected]
