"""The water the plants move in: an irrotational current v_c(t) in NED, constant or varying.

A varying current is a first-order Gauss-Markov process per NED axis around a mean (Fossen 2021,
sec. 8.1: V_dot + mu V = w, w white noise), drawn once before the run at a sample time T_s from
its exact discretisation,

    V_{k+1} = V_mean + phi (V_k - V_mean) + sigma sqrt(1 - phi^2) n_k,  phi = exp(-T_s / T_c),

which keeps the stationary standard deviation sigma for any T_s (T_c = 1/mu, n_k ~ N(0, 1)); V_0
is a draw of the stationary distribution. Between samples the current is linear in t, so that its
acceleration a_c, which the added-mass forces feel (:mod:`uvms.model.dynamics`), is the bounded
slope of the segment rather than the derivative of white noise, which does not exist. That slope
steps every T_s by about sigma sqrt(2 / (T_c T_s)): T_s is the bandwidth the current is given,
and a short one is felt as a train of added-mass force steps (with the paper's AGSTA gains,
T_s = 0.1 s instead of 1 s, sigma = 0.05 m/s, T_c = 60 s saturate Eelume's thrusters 72 % of the
time instead of 1.2 %: docs/robustness.md).
:func:`water_at` sets the one (v_c, a_c) that every plant of a simulation shares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled import njit, struct


@struct
@dataclass(frozen=True)
class Water:
    """v_c(t) as samples every ``period`` seconds from t = 0, linear in between and held after
    the last; ``vc``, ``ac`` are the velocity [m/s] and acceleration [m/s^2] at the time of the
    last :func:`water_at`, the arrays every plant reads."""

    samples: np.ndarray  # (n, 3) NED
    period: float
    vc: np.ndarray  # (3,)
    ac: np.ndarray  # (3,)

    @classmethod
    def constant(cls, velocity) -> Water:
        v = np.asarray(velocity, dtype=float).reshape(1, 3)
        return cls(v.copy(), 1.0, v[0].copy(), np.zeros(3))

    @classmethod
    def gauss_markov(cls, mean, std, time_constant: float, sample_time: float, duration: float,
                     rng: np.random.Generator) -> Water:
        """A stationary first-order Gauss-Markov current (module doc) over [0, duration].

        Args:
            mean: V_mean in NED [m/s] (3).
            std: the stationary standard deviation sigma per NED axis [m/s] (3).
            time_constant: T_c = 1/mu [s], > 0.
            sample_time: T_s [s], > 0.
            duration: how long the samples must last [s].
            rng: the run's random generator.
        """
        mean, std = np.asarray(mean, dtype=float), np.asarray(std, dtype=float)
        n = int(np.ceil(duration / sample_time)) + 2
        phi = np.exp(-sample_time / time_constant)
        noise = rng.standard_normal((n, 3))
        dev = np.empty((n, 3))
        dev[0] = std * noise[0]
        kick = std * np.sqrt(1.0 - phi * phi)
        for k in range(1, n):
            dev[k] = phi * dev[k - 1] + kick * noise[k]
        samples = mean + dev
        water = cls(samples, float(sample_time), samples[0].copy(), np.zeros(3))
        water_at(water.ref, 0.0)
        return water

    def velocity(self, t: np.ndarray) -> np.ndarray:
        """v_c at the times ``t`` (an array) [m/s], as :func:`water_at` computes it."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.stack([np.interp(t / self.period, np.arange(len(self.samples)), self.samples[:, i])
                         for i in range(3)], axis=1)


@njit(cache=True, fastmath=False)
def water_at(w, t):  # pragma: no cover - compiled
    """Set ``w.vc``, ``w.ac`` to the current at time t [s]."""
    n = w.samples.shape[0]
    s = t / w.period
    i = int(np.floor(s))
    if n == 1 or i >= n - 1:
        for a in range(3):
            w.vc[a] = w.samples[n - 1, a]
            w.ac[a] = 0.0
        return
    if i < 0:
        i = 0
    f = s - i
    for a in range(3):
        d = w.samples[i + 1, a] - w.samples[i, a]
        w.vc[a] = w.samples[i, a] + f * d
        w.ac[a] = d / w.period


@dataclass(frozen=True)
class CurrentModel:
    """The current of a mission: a mean and, if ``std`` is not zero, a Gauss-Markov variation.

    Attributes:
        mean: V_mean in NED [m/s].
        std: the stationary sigma per NED axis [m/s].
        time_constant: T_c [s].
        sample_time: T_s [s].
    """

    mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    time_constant: float = 60.0
    sample_time: float = 1.0

    @property
    def constant(self) -> bool:
        return not any(self.std)

    def water(self, duration: float, rng: np.random.Generator) -> Water:
        """The current of one run over [0, duration] (a draw of ``rng`` if it varies)."""
        if self.constant:
            return Water.constant(self.mean)
        return Water.gauss_markov(self.mean, self.std, self.time_constant, self.sample_time, duration, rng)
