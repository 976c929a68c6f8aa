"""The paper's model in plain numpy, stepped as the public Python shepherding environments step
theirs: attraction, bounded repulsion and every shepherd's repulsion, forward Euler at its
largest stable fixed step (dt = 1/(m_a·N), at least T/dt sub-steps per control period), one
environment. The stand-in `scripts/gym-bench.py` and `scripts/multi-bench.py` time against.
"""

import time

import numpy as np

import shepherd


def euler_rate(n_sheep, n_shepherds, period, seconds):
    """Control periods per second of the stand-in, and its Euler sub-steps per period."""
    p = shepherd.load().config["model"]
    m_a, m_b, M_b, g1, l_y = p["m_a"], p["m_b"], p["M_b"], p["gamma1"], p["l_y"]
    l_b = m_b / M_b
    g2 = g1 * np.exp(1.0 / l_y)
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 30, size=(n_sheep, 2))
    # The first shepherd where the figures put it, the others near it.
    y = np.array([[30.0, 30.0]] * n_shepherds)
    y[1:] += rng.uniform(-1, 1, size=(n_shepherds - 1, 2))
    dt = 1.0 / (m_a * n_sheep)
    sub = int(np.ceil(period / dt))
    dt = period / sub

    def rhs(x, y):
        d = x[:, None, :] - x[None, :, :]
        r2 = (d ** 2).sum(-1)
        np.fill_diagonal(r2, np.inf)
        far = r2 > l_b * l_b
        s = np.where(far, m_b / r2, M_b / np.sqrt(r2))
        f = (-m_a * d).sum(1) + (s[..., None] * d).sum(1)
        e = x[:, None, :] - y[None, :, :]  # (N, M, 2)
        q2 = (e ** 2).sum(-1)
        sy = np.where(q2 > l_y * l_y, g1 / q2, g2 / q2 * np.exp(-1.0 / np.sqrt(q2)))
        return f + (sy[..., None] * e).sum(1)

    u = -np.ones((n_shepherds, 2))
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(sub):
            x = x + dt * rhs(x, y)
            y = y + dt * u
        steps += 1
    return steps / (time.perf_counter() - t0), sub
