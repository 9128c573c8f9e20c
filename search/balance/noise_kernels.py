"""Compiled kernels of the balance model under execution noise: P(goal | planned action, noise).

The robot executes ``v = planned + e``, ``e`` Gaussian and independent per treatment (the
standard deviations of :class:`search.Noise`; a cube already placed has none). A drop is never
executed below the floor of the drop range: its executed value ``max(d + e, floor)`` enters as
the Gaussian with that clipped normal's mean and variance (:func:`clipped_drop`).

The model's answer for one executed action is a product of logistic balance causes,
``P(goal | v) = prod_c sigmoid(t_c(v))``, and each cause's logit is, up to a term that only
matters where the cause holds with P > 1 - 1e-8,

    t_c(v) = w_0 + w_drop d_k - |q_c . v|,   q_c . v = w_over O_kl + w_land S_kl,

(``O_kl`` the signed overhang, ``S_kl`` the signed sum of the offsets the landing is measured
from, both linear in ``v``): the smaller of two linear functions of ``v``. So
``sigmoid(t_c) = sigmoid(a_c + g_c+ . v) sigmoid(a_c + g_c- . v)`` to the same precision, and
``P(goal | planned, noise) = E[prod_j sigmoid(a_j + g_j . v)]``, a Gaussian expectation of a
product of logistic factors of linear functions of the action.

It is computed by assumed-density filtering (ADF, one pass of expectation propagation): the
Gaussian of ``v`` is multiplied by one factor at a time and projected back onto a Gaussian of the
same first two moments, the normalisers multiplying to P. A factor depends on ``v`` only through
``u = a + g . v``, Gaussian with mean ``m`` and variance ``s2``, so each step is one-dimensional:
``Z = E[sigmoid(u)]`` and the derivatives of ``log Z`` in ``m``, with the logistic written as a
scale mixture of eight normal CDFs (:data:`MIXTURE`; relative error of its tail below 0.07% down
to 1e-13), which makes the three closed-form. Factors are taken the likeliest to fail first
(the first one is exact; later ones see the Gaussian the earlier left). The error of this rule
against Monte Carlo is measured in ``benchmarks/noise_accuracy.py``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["MIXTURE", "clipped_drop", "p_noisy"]

#: ``sigmoid(t) ~= sum_k w_k Phi(t / s_k)``: scales ``s_k`` (row 0) and weights ``w_k`` (row 1),
#: fitted by least squares on ``log(1 - sigmoid(t))`` for t in [0, 30] (the logistic is a
#: scale mixture of normals; eight scales leave a largest error of 0.065% in a tail's log).
MIXTURE = np.array(
    [
        [
            1.086417190247575,
            1.5709196419145153,
            2.14113084743771,
            2.7669113089422654,
            3.430393963241545,
            4.136944140049405,
            4.918482862133808,
            5.86542941261037,
        ],
        [
            0.20998055560007498,
            0.438201774659837,
            0.25985271649247116,
            0.07771606383069321,
            0.013032401699226223,
            0.0011699042004930822,
            4.614613342508315e-05,
            4.3738377658151443e-07,
        ],
    ]
)

_SQRT2 = math.sqrt(2.0)
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
#: A factor whose failure under the current Gaussian is below this changes nothing.
NEGLIGIBLE = 1e-16


@njit(cache=True, nogil=True)
def _log_cdf_and_mills(z):
    """``log Phi(z)`` and the inverse Mills ratio ``phi(z) / Phi(z)``, stable for z << 0."""
    if z > -35.0:
        cdf = 0.5 * math.erfc(-z / _SQRT2)
        lp = math.log(cdf)
        return lp, math.exp(-0.5 * z * z - _LOG_SQRT_2PI - lp)
    z2 = z * z
    s = 1.0 - 1.0 / z2 + 3.0 / (z2 * z2) - 15.0 / (z2 * z2 * z2)
    return -0.5 * z2 - _LOG_SQRT_2PI - math.log(-z) + math.log(s), -z / s


@njit(cache=True, nogil=True)
def _failure(m, s2, mix):
    """``1 - E[sigmoid(u)]`` for ``u ~ N(m, s2)``."""
    f = 0.0
    for k in range(mix.shape[1]):
        f += mix[1, k] * 0.5 * math.erfc(m / math.sqrt(s2 + mix[0, k] * mix[0, k]) / _SQRT2)
    return f


@njit(cache=True, nogil=True)
def _tilt(m, s2, mix):
    """``log Z``, ``d log Z / dm`` and ``d2 log Z / dm2`` of ``Z = E[sigmoid(u)]``,
    ``u ~ N(m, s2)``."""
    n = mix.shape[1]
    logs = np.empty(n)
    g1 = np.empty(n)
    g2 = np.empty(n)
    top = -np.inf
    for k in range(n):
        c = math.sqrt(s2 + mix[0, k] * mix[0, k])
        z = m / c
        lp, r = _log_cdf_and_mills(z)
        logs[k] = math.log(mix[1, k]) + lp
        g1[k] = r / c
        g2[k] = -z * r / (c * c)
        top = max(top, logs[k])
    s0 = 0.0
    s1 = 0.0
    s2_ = 0.0
    for k in range(n):
        w = math.exp(logs[k] - top)
        s0 += w
        s1 += w * g1[k]
        s2_ += w * g2[k]
    d1 = s1 / s0
    d2 = s2_ / s0 - d1 * d1
    logz = math.log1p(-_failure(m, s2, mix)) if m > 0.0 else top + math.log(s0)
    return logz, d1, d2


@njit(cache=True, nogil=True)
def clipped_drop(d, sd, floor):
    """Mean and variance of ``max(d + sd Z, floor)``, Z standard normal."""
    if sd <= 0.0:
        return max(d, floor), 0.0
    a = (floor - d) / sd
    cdf = 0.5 * math.erfc(-a / _SQRT2)
    pdf = math.exp(-0.5 * a * a - _LOG_SQRT_2PI)
    mean = floor * cdf + d * (1.0 - cdf) + sd * pdf
    second = floor * floor * cdf + d * d * (1.0 - cdf) + 2.0 * d * sd * pdf
    second += sd * sd * ((1.0 - cdf) + a * pdf)
    return mean, max(second - mean * mean, 0.0)


@njit(cache=True, nogil=True)
def p_noisy(mu0, var0, fa, fg, fstage, first, last, mix):
    """ADF estimate of ``E[prod_j sigmoid(fa_j + fg_j . v)]``, ``v ~ N(mu0, diag(var0))``, over
    the factors of stages ``first..last``.

    Parameters
    ----------
    mu0, var0
        Mean and variance of every executed treatment (a placed cube's variance is 0).
    fa, fg, fstage
        The factors: intercepts (J,), weights over the treatments (J, D), stages (J,).
    first, last
        The stages in scope.
    mix
        :data:`MIXTURE`.
    """
    d = mu0.shape[0]
    nf = fa.shape[0]
    mu = mu0.copy()
    cov = np.zeros((d, d))
    for i in range(d):
        cov[i, i] = var0[i]
    order = np.empty(nf, np.int64)
    fail = np.empty(nf)
    n = 0
    for j in range(nf):
        if fstage[j] < first or fstage[j] > last:
            continue
        m = fa[j]
        s2 = 0.0
        for i in range(d):
            m += fg[j, i] * mu0[i]
            s2 += fg[j, i] * fg[j, i] * var0[i]
        f = _failure(m, s2, mix)
        pos = n  # insertion: the likeliest to fail first
        while pos > 0 and fail[pos - 1] < f:
            fail[pos] = fail[pos - 1]
            order[pos] = order[pos - 1]
            pos -= 1
        fail[pos] = f
        order[pos] = j
        n += 1
    logp = 0.0
    sg = np.empty(d)
    for q in range(n):
        if fail[q] < NEGLIGIBLE:
            break
        j = order[q]
        m = fa[j]
        s2 = 0.0
        for i in range(d):
            m += fg[j, i] * mu[i]
            acc = 0.0
            for k in range(d):
                acc += cov[i, k] * fg[j, k]
            sg[i] = acc
        for i in range(d):
            s2 += fg[j, i] * sg[i]
        logz, d1, d2 = _tilt(m, max(s2, 0.0), mix)
        logp += logz
        for i in range(d):
            mu[i] += sg[i] * d1
            for k in range(d):
                cov[i, k] += sg[i] * sg[k] * d2
    return math.exp(logp)
