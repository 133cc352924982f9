"""Checks of the numpy reference itself against hand-derived closed forms, so that the
Rust cross-check (fmu/core/tests/core_reference.rs) compares against something trustworthy."""

import numpy as np

import gp_reference as ref


def line_demo(start, goal, n):
    s = np.linspace(0.0, 1.0, n)[:, None]
    return np.asarray(start) + (np.asarray(goal) - np.asarray(start)) * s


def test_one_point_closed_form():
    start, goal = [0.3, 0.0, 0.4], [0.6, 0.2, 0.1]
    demo = line_demo(start, goal, 5)
    q = np.array([[0.7, 0.15, 0.12]])
    ls, sf, sn = [0.2, 0.3, 0.25], 0.15, 0.03
    mean, std = ref.predict(demo[None], q, ls, sf, sn)
    k = np.exp(-0.5 * np.sum(((q[0] - demo[-1]) / ls) ** 2))
    w = sf**2 * k / (sf**2 + sn**2)
    np.testing.assert_allclose(mean[0], start + w * (demo - start), atol=1e-14)
    np.testing.assert_allclose(std[0], np.sqrt(sf**2 - (sf**2 * k) ** 2 / (sf**2 + sn**2)), atol=1e-14)


def test_far_query_falls_back_to_the_start_with_prior_std():
    demo = line_demo([0.3, 0.0, 0.4], [0.6, 0.2, 0.1], 4)
    mean, std = ref.predict(demo[None], np.array([[50.0, 50.0, 50.0]]), [0.3] * 3, 0.1, 0.01)
    np.testing.assert_allclose(mean[0], np.tile([0.3, 0.0, 0.4], (4, 1)), atol=1e-14)
    np.testing.assert_allclose(std[0], 0.1, atol=1e-14)
    assert abs(ref.trajectory_uncertainty(std)[0] - 0.3) < 1e-14


def test_two_points_closed_form():
    start = np.array([0.3, 0.0, 0.4])
    a = line_demo(start, [0.6, 0.2, 0.1], 3)
    b = line_demo(start, [0.5, -0.2, 0.2], 3)
    q = np.array([0.55, 0.05, 0.12])
    ls, sf, sn = 0.3, 0.2, 0.02
    kk = lambda x, y: sf**2 * np.exp(-0.5 * np.sum((x - y) ** 2) / ls**2)
    big = np.array([[kk(a[-1], a[-1]) + sn**2, kk(a[-1], b[-1])], [kk(a[-1], b[-1]), kk(b[-1], b[-1]) + sn**2]])
    ks = np.array([kk(q, a[-1]), kk(q, b[-1])])
    det = big[0, 0] * big[1, 1] - big[0, 1] ** 2
    inv = np.array([[big[1, 1], -big[0, 1]], [-big[0, 1], big[0, 0]]]) / det
    wts = ks @ inv
    mean, std = ref.predict(np.stack([a, b]), q[None], [ls] * 3, sf, sn)
    np.testing.assert_allclose(mean[0], start + wts[0] * (a - start) + wts[1] * (b - start), atol=1e-14)
    np.testing.assert_allclose(std[0], np.sqrt(sf**2 - ks @ inv @ ks), atol=1e-14)


def test_fitted_amplitude_of_one_demonstration():
    # One demonstration: Kt = 1 + rho^2, so s_f^2 = r^2 / (1 + rho^2) + eps^2.
    demo = line_demo([0.3, 0.0, 0.4], [0.6, 0.2, 0.1], 6)
    amp = ref.fitted_amplitudes(demo[None], [0.3] * 3, 0.1, 1e-3)
    r = demo - demo[0]
    np.testing.assert_allclose(amp, np.sqrt(r**2 / 1.01 + 1e-6), atol=1e-15)


def test_marginalised_amplitudes_with_one_demonstration_are_sqrt_pi_over_2_times_ml():
    # nu = 2 with one pseudo-demonstration of amplitude = the floor: E|T_2| = sqrt(2).
    demo = line_demo([0.3, 0.0, 0.4], [0.6, 0.2, 0.1], 6)[None]
    ml = ref.fitted_amplitudes(demo, [0.3] * 3, 0.05, 1e-3)
    marginal = ref.marginalised_amplitudes(demo, [0.3] * 3, 0.05, 1, 1e-3)
    np.testing.assert_allclose(marginal, ml * np.sqrt(np.pi / 2), rtol=1e-13)
