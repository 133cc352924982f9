"""Independent numpy implementation of gpdmp's per-time-step GPs (Maeda et al. 2017, Eq. 1-5).

Written from the equations, not from the Rust code: one plain GP per time step and axis,
dense `numpy.linalg.solve` instead of a shared Cholesky factor, and brute-force
re-conditioning for the expected-reduction policy.

Model (gpdmp/fmu/core/src/gp/mod.rs module doc): the prior mean is the mean start position of the
demonstrations, constant over time; k(a, b) = s_f^2 [exp(-1/2 sum_j (a_j - b_j)^2 / l_j^2)
+ w (a - o).(b - o) / R^2], the second term only when the case gives "linear" (weight w,
origin o, reach R); observations carry noise s_n^2.

- "fixed" mode: s_f = signal_std and s_n = noise_std for every step and axis.
- "fitted" mode: shared l and rho = noise ratio; per step and axis the amplitude is
  s_f^2 = r^T Kt^{-1} r / D + eps^2 (Kt = unit kernel + rho^2 I, r = residuals) and
  s_n = rho s_f; that amplitude is the maximiser of the likelihood times the prior
  p(s_f^2) ~ exp(-D eps^2 / (2 s_f^2)). The MAP objective of the shared parameters (that
  posterior at the maximising amplitudes) is evaluated here directly (slogdet, solve) so
  that its gradient at the Rust optimum can be checked.
- "fitted" with "noise": "per_step": the noise s_n = rho * rms over the axes of the step's
  amplitudes, shared by its three axes; the three amplitudes of a step maximise the step's
  likelihood times their priors jointly. The marginalised amplitudes keep each output's
  ratio s_n^2 / s_f^2 and integrate its scale out.
- "fitted" with "noise": "bridge": the same, but s_n = rho * b_n with the bridge
  b_n = (mean reach * peak share) * (4 s_n (1 - s_n) + end share), s_n the demonstrations'
  mean share of their path length covered by step n; it does not depend on the amplitudes.

Usage: gp_reference.py CASE.json  -> prints a JSON result on stdout.
"""

import json
import math
import sys

import numpy as np


def unit_kernel(a, b, length_scales, linear=None):
    """exp(-1/2 (a-b)^T W (a-b)), W = diag(1/l^2), plus the linear term if given;
    a: (P,3), b: (Q,3) -> (P,Q)."""
    d = (a[:, None, :] - b[None, :, :]) / np.asarray(length_scales)[None, None, :]
    k = np.exp(-0.5 * np.sum(d * d, axis=2))
    if linear is not None:
        origin = np.asarray(linear["origin"], dtype=float)
        k = k + linear["weight"] * (a - origin) @ (b - origin).T / linear["reach"] ** 2
    return k


def predict(demos, queries, length_scales, amplitudes, noise_stds, linear=None):
    """Mean (Eq. 3) and latent std (sqrt of Eq. 4) per query, step and axis.

    demos: (D, N, 3); queries: (C, 3); amplitudes, noise_stds: (N, 3) or scalars.
    Returns mean (C, N, 3), std (C, N, 3).
    """
    demos = np.asarray(demos, dtype=float)
    queries = np.asarray(queries, dtype=float)
    n_demos, n_steps, _ = demos.shape
    contexts = demos[:, -1, :]
    prior = demos[:, 0, :].mean(axis=0)
    amplitudes = np.broadcast_to(np.asarray(amplitudes, dtype=float), (n_steps, 3))
    noise_stds = np.broadcast_to(np.asarray(noise_stds, dtype=float), (n_steps, 3))
    kxx = unit_kernel(contexts, contexts, length_scales, linear)
    kqx = unit_kernel(queries, contexts, length_scales, linear)
    kqq = np.diag(unit_kernel(queries, queries, length_scales, linear))
    mean = np.empty((len(queries), n_steps, 3))
    std = np.empty((len(queries), n_steps, 3))
    for n in range(n_steps):
        for a in range(3):
            sf2 = amplitudes[n, a] ** 2
            big_k = sf2 * kxx + noise_stds[n, a] ** 2 * np.eye(n_demos)
            k_star = sf2 * kqx
            residual = demos[:, n, a] - prior[a]
            mean[:, n, a] = prior[a] + k_star @ np.linalg.solve(big_k, residual)
            var = sf2 * kqq - np.sum(k_star * np.linalg.solve(big_k, k_star.T).T, axis=1)
            std[:, n, a] = np.sqrt(np.maximum(var, 0.0))
    return mean, std


def trajectory_uncertainty(std):
    """Eq. 5: (1/N) sum_n sqrt((s_x + s_y + s_z)^2), std: (..., N, 3)."""
    return np.mean(np.abs(std.sum(axis=-1)), axis=-1)


def fitted_amplitudes(demos, length_scales, noise_ratio, floor, linear=None):
    """Closed-form per-step, per-axis signal std given the shared parameters."""
    demos = np.asarray(demos, dtype=float)
    n_demos = demos.shape[0]
    contexts = demos[:, -1, :]
    prior = demos[:, 0, :].mean(axis=0)
    kt = unit_kernel(contexts, contexts, length_scales, linear) + noise_ratio**2 * np.eye(n_demos)
    residuals = demos - prior[None, None, :]
    amp = np.empty(demos.shape[1:])
    for n in range(demos.shape[1]):
        for a in range(3):
            r = residuals[:, n, a]
            amp[n, a] = np.sqrt(r @ np.linalg.solve(kt, r) / n_demos + floor**2)
    return amp


def marginalised_amplitudes(demos, length_scales, noise_ratio, prior_dof, prior_std, linear=None):
    """Amplitudes integrated out under a scaled-inverse-chi^2(prior_dof, prior_std^2) prior:
    the Student-t prediction with nu = prior_dof + D degrees of freedom and scale^2
    (prior_dof prior_std^2 + r^T K^-1 r) / nu, as the Gaussian std of equal E|e|."""
    demos = np.asarray(demos, dtype=float)
    n_demos = demos.shape[0]
    contexts = demos[:, -1, :]
    prior = demos[:, 0, :].mean(axis=0)
    kt = unit_kernel(contexts, contexts, length_scales, linear) + noise_ratio**2 * np.eye(n_demos)
    residuals = demos - prior[None, None, :]
    nu = prior_dof + n_demos
    mean_abs_t = 2 * math.sqrt(nu) * math.exp(math.lgamma((nu + 1) / 2) - math.lgamma(nu / 2))
    mean_abs_t /= math.sqrt(math.pi) * (nu - 1)
    amp = np.empty(demos.shape[1:])
    for n in range(demos.shape[1]):
        for a in range(3):
            r = residuals[:, n, a]
            scale = math.sqrt((prior_dof * prior_std**2 + r @ np.linalg.solve(kt, r)) / nu)
            amp[n, a] = scale * mean_abs_t / math.sqrt(2 / math.pi)
    return amp


def log_posterior(theta, demos, floor, prior_centre, prior_log_std, linear=None):
    """The MAP objective over theta = (ln l1, ln l2, ln l3, ln rho): per output the log
    marginal likelihood plus the amplitude prior at the maximising amplitude, summed over
    steps and axes, divided by the number of steps, plus log-normal priors on theta
    (constants dropped); the linear term, if given, is held."""
    demos = np.asarray(demos, dtype=float)
    n_demos, n_steps, _ = demos.shape
    length_scales = np.exp(theta[:3])
    rho = np.exp(theta[3])
    contexts = demos[:, -1, :]
    prior = demos[:, 0, :].mean(axis=0)
    kt = unit_kernel(contexts, contexts, length_scales, linear) + rho**2 * np.eye(n_demos)
    _, logdet = np.linalg.slogdet(kt)
    total = 0.0
    for n in range(n_steps):
        for a in range(3):
            r = demos[:, n, a] - prior[a]
            s = r @ np.linalg.solve(kt, r)
            sf2 = s / n_demos + floor**2
            # Gaussian log likelihood with covariance sf2 * kt plus the amplitude prior
            # ln p(sf2) = -D eps^2 / (2 sf2) whose maximiser is sf2 above, up to constants.
            log_lik = -0.5 * (s / sf2) - 0.5 * n_demos * np.log(sf2) - 0.5 * logdet
            total += log_lik - n_demos * floor**2 / (2.0 * sf2)
    dev = np.asarray(theta) - np.asarray(prior_centre)
    return total / n_steps - np.sum(dev * dev) / (2.0 * prior_log_std**2)


def bridge_profile(demos, peak_share, end_share, min_reach):
    """b_n (N): the mean reach (at least min_reach) times peak_share, times 4 s (1 - s) + end_share."""
    demos = np.asarray(demos, dtype=float)
    lengths = np.linalg.norm(np.diff(demos, axis=1), axis=2)
    covered = np.concatenate([np.zeros((len(demos), 1)), np.cumsum(lengths, axis=1)], axis=1)
    s = (covered / covered[:, -1:]).mean(axis=0)
    reach = max(np.linalg.norm(demos[:, -1] - demos[:, 0], axis=1).mean(), min_reach)
    return reach * peak_share * (4 * s * (1 - s) + end_share)


def step_noise_amplitudes(demos, length_scales, noise_ratio, floor, prior_dof=None, prior_std=None, linear=None,
                          bridge=None):
    """Amplitudes (N, 3) and noise stds (N, 3) with a noise per step shared by the axes: per
    step the three variances v maximise sum_a [log N(r_a; 0, v_a K + s_n^2 I) - D eps^2/(2 v_a)]
    with s_n^2 = rho^2 mean(v), or rho^2 bridge[n]^2 if a bridge profile is given, by Newton's
    method in ln v on the dense gradient (the GP derivative formula tr((a a^T - C^-1) dC) / 2)
    and its finite-difference Hessian."""
    demos = np.asarray(demos, dtype=float)
    n_demos, n_steps, _ = demos.shape
    contexts = demos[:, -1, :]
    prior = demos[:, 0, :].mean(axis=0)
    kxx = unit_kernel(contexts, contexts, length_scales, linear)
    eye = np.eye(n_demos)
    residuals = demos - prior[None, None, :]
    rho2 = noise_ratio**2

    def noise_variance(v, n):
        return rho2 * v.mean() if bridge is None else rho2 * bridge[n] ** 2

    slope = rho2 / 3 if bridge is None else 0.0

    def gradient(u, n):
        v = np.exp(u)
        noise = noise_variance(v, n)
        own, shared = np.empty(3), 0.0
        for a in range(3):
            c_inv = np.linalg.inv(v[a] * kxx + noise * eye)
            alpha = c_inv @ residuals[:, n, a]
            w = np.outer(alpha, alpha) - c_inv
            own[a] = 0.5 * np.sum(w * kxx) + 0.5 * n_demos * floor**2 / v[a] ** 2
            shared += 0.5 * np.trace(w)
        return v * (own + slope * shared)

    amp = np.empty((n_steps, 3))
    noise = np.empty((n_steps, 3))
    s = np.empty((n_steps, 3))
    for n in range(n_steps):
        u = np.log(np.array([residuals[:, n, a] @ np.linalg.solve(kxx + rho2 * eye, residuals[:, n, a]) / n_demos
                             + floor**2 for a in range(3)]))
        for _ in range(100):
            g = gradient(u, n)
            h = 1e-5
            hessian = np.array([(gradient(u + h * e, n) - gradient(u - h * e, n)) / (2 * h) for e in np.eye(3)])
            step = -np.linalg.solve(0.5 * (hessian + hessian.T), g)
            u = u + np.clip(step, -1.0, 1.0)
            if np.max(np.abs(step)) < 1e-13:
                break
        v = np.exp(u)
        noise_var = noise_variance(v, n)
        for a in range(3):
            r = residuals[:, n, a]
            s[n, a] = r @ np.linalg.solve(kxx + noise_var / v[a] * eye, r)
        amp[n] = np.sqrt(v)
        noise[n] = math.sqrt(noise_var)
    if prior_dof is not None:
        nu = prior_dof + n_demos
        mean_abs_t = 2 * math.sqrt(nu) * math.exp(math.lgamma((nu + 1) / 2) - math.lgamma(nu / 2))
        mean_abs_t /= math.sqrt(math.pi) * (nu - 1)
        marginal = np.sqrt((prior_dof * prior_std**2 + s) / nu) * mean_abs_t / math.sqrt(2 / math.pi)
        # the same ratio s_n^2 / v_a, the scale integrated out
        noise = noise / amp * marginal
        amp = marginal
    return amp, noise


def expected_totals(demos, candidates, length_scales, signal_std, noise_std, linear=None):
    """For each candidate c: sum of Eq. 5 over all candidates after adding a
    demonstration at c, by brute force (the positions do not matter for the variance)."""
    demos = np.asarray(demos, dtype=float)
    candidates = np.asarray(candidates, dtype=float)
    totals = []
    for c in candidates:
        # Any trajectory ending at c will do; shift the first demonstration's shape.
        extra = demos[0] - demos[0, -1] + c
        _, std = predict(np.concatenate([demos, extra[None]]), candidates, length_scales, signal_std, noise_std, linear)
        totals.append(float(np.sum(trajectory_uncertainty(std))))
    return totals


def run(case):
    demos = np.asarray(case["demos"], dtype=float)
    queries = np.asarray(case["queries"], dtype=float)
    linear = case.get("linear")
    out = {}
    if case["mode"] == "fixed":
        ls, sf, sn = case["length_scales"], case["signal_std"], case["noise_std"]
        mean, std = predict(demos, queries, ls, sf, sn, linear)
        out["expected_totals"] = expected_totals(demos, queries, ls, sf, sn, linear)
    else:
        ls, rho, floor = case["length_scales"], case["noise_ratio"], case["amplitude_floor"]
        marginalised = case.get("treatment") == "marginalised"
        if case.get("noise") in ("per_step", "bridge"):
            prior = (case["marginal_prior_dof"], case["marginal_prior_std"]) if marginalised else (None, None)
            bridge = None
            if case["noise"] == "bridge":
                bridge = bridge_profile(
                    demos, case["bridge_peak_share"], case["bridge_end_share"], case["bridge_min_reach"]
                )
            amp, noise = step_noise_amplitudes(demos, ls, rho, floor, *prior, linear=linear, bridge=bridge)
            out["expected_totals"] = expected_totals(demos, queries, ls, amp, noise, linear)
        elif marginalised:
            amp = marginalised_amplitudes(
                demos, ls, rho, case["marginal_prior_dof"], case["marginal_prior_std"], linear
            )
            noise = rho * amp
        else:
            amp = fitted_amplitudes(demos, ls, rho, floor, linear)
            noise = rho * amp
        mean, std = predict(demos, queries, ls, amp, noise, linear)
        theta = np.log(np.append(np.asarray(ls, dtype=float), rho))
        args = (demos, floor, case["prior_centre"], case["prior_log_std"], linear)
        h = 1e-5
        grad = []
        for j in range(4):
            up, down = theta.copy(), theta.copy()
            up[j] += h
            down[j] -= h
            grad.append((log_posterior(up, *args) - log_posterior(down, *args)) / (2 * h))
        out["objective_gradient"] = grad
        out["objective"] = log_posterior(theta, *args)
    out["mean"] = mean.tolist()
    out["std"] = std.tolist()
    out["u"] = trajectory_uncertainty(std).tolist()
    return out


if __name__ == "__main__":
    with open(sys.argv[1], encoding="utf-8") as f:
        json.dump(run(json.load(f)), sys.stdout)
