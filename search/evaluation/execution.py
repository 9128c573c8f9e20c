"""Executing plans with the robot's error: the paired draws of the closed loop under noise.

:func:`execute` adds to every planned ``xOff_i, yOff_i, dropOff_i`` the error a hand of the
given :class:`search.Noise` makes, drawn from ``(seed, sample, cube, variable)`` alone: a tower
is executed with the same errors whatever plan it carries, so the uncorrected baseline and
every policy meet the same hand (a paired comparison), in any order, batch or mode. A drop is
never executed below the floor of the drop range.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from search.core.errors import InputError
from search.core.noise import DROP_FLOOR, Noise
from stackfix.variables import CUBE_TREATMENTS, cube_of, treatment_of

__all__ = ["NOISE_STREAM", "OBSERVATION_STREAM", "errors", "execute", "observe"]

#: Streams of the noise draws start here, far from the sampling streams of the data sets
#: (``3 * (cube - 1) + k``), so a noise seed equal to a data set's seed draws other numbers.
NOISE_STREAM = 1 << 20
#: Streams of a camera's errors (where it sees a placed cube), apart from the hand's.
OBSERVATION_STREAM = 2 << 20


def errors(
    names, samples: np.ndarray, noise: Noise, seed: int, stream: int = NOISE_STREAM
) -> dict[str, np.ndarray]:
    """The hand's error on each treatment of each tower (m, before the drop floor).

    Parameters
    ----------
    names
        Treatments ``xOff_i, yOff_i, dropOff_i``.
    samples
        The towers' sample indices (non-negative integers).
    noise
        Standard deviations.
    seed
        The noise seed.
    stream
        Where the streams of these draws start (the hand's, or a camera's).

    Returns
    -------
    dict
        Name -> errors, one per sample.

    Examples
    --------
    >>> e = errors(["xOff_1"], np.array([0, 1, 2]), Noise(xy=0.002), seed=7)
    >>> e["xOff_1"].shape, bool(abs(e["xOff_1"]).max() < 0.01)
    ((3,), True)
    >>> again = errors(["xOff_1"], np.array([2]), Noise(xy=0.002), seed=7)["xOff_1"]
    >>> bool(again[0] == e["xOff_1"][2])  # a tower's draw does not depend on the others
    True
    """
    from scipy.special import ndtri

    from mjxstack.sampling import uniform01

    samples = np.asarray(samples)
    whole = np.issubdtype(samples.dtype, np.integer)
    if samples.ndim != 1 or not whole or (len(samples) and samples.min() < 0):
        msg = "noise draws need the towers' sample indices as non-negative integers"
        raise InputError(msg)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        msg = f"the noise seed must be an integer >= 0, got {seed!r}"
        raise InputError(msg)
    out = {}
    for name in names:
        sd = noise.sd_of(name)
        at = stream + 3 * (cube_of(name) - 1) + CUBE_TREATMENTS.index(treatment_of(name))
        if sd == 0.0:
            out[name] = np.zeros(len(samples))
        else:
            out[name] = sd * ndtri(uniform01(int(seed), samples.astype(np.uint64), at))
    return out


def execute(
    plan: Mapping[str, np.ndarray], samples: np.ndarray, noise: Noise, seed: int
) -> dict[str, np.ndarray]:
    """The executed actions: ``plan`` plus :func:`errors`, every drop at least the floor.

    Parameters
    ----------
    plan
        Treatment name -> planned values (m), one per sample.
    samples, noise, seed
        As :func:`errors`.

    Returns
    -------
    dict
        Name -> executed values.

    Examples
    --------
    >>> plan = {"xOff_1": np.zeros(2), "yOff_1": np.zeros(2), "dropOff_1": np.full(2, 0.005)}
    >>> out = execute(plan, np.array([0, 1]), Noise(xy=0.002, drop=0.001), seed=3)
    >>> bool((out["dropOff_1"] >= 0.005).all()), bool((out["xOff_1"] != 0).all())
    (True, True)
    """
    if noise.is_zero:
        return {t: np.asarray(v, dtype=np.float64).copy() for t, v in plan.items()}
    err = errors(list(plan), samples, noise, seed)
    out = {}
    for t, v in plan.items():
        x = np.asarray(v, dtype=np.float64) + err[t]
        out[t] = np.maximum(x, DROP_FLOOR) if treatment_of(t) == "dropOff" else x
    return out


def observe(
    landed: Mapping[str, np.ndarray],
    commanded: Mapping[str, np.ndarray],
    samples: np.ndarray,
    hand: Noise,
    camera: Noise,
    seed: int,
) -> dict[str, np.ndarray]:
    """Where a robot believes its placed cubes are: each offset seen by a camera of
    ``camera``'s error (its own draws per tower, paired like the hand's) and combined with the
    command (:func:`search.core.noise.posterior_mean`); a drop is taken as executed.

    Examples
    --------
    >>> landed, commanded = {"xOff_1": np.array([0.004])}, {"xOff_1": np.array([0.0])}
    >>> seen = observe(landed, commanded, np.array([0]), Noise(xy=0.002), Noise(), 1)
    >>> float(seen["xOff_1"][0])  # an exact camera sees where the cube landed
    0.004
    """
    from search.core.noise import posterior_mean

    camera = Noise(xy=camera.xy)  # a drop is not seen: its cube has landed
    if camera.is_zero:
        return {t: np.asarray(v) for t, v in landed.items()}
    err = errors(list(landed), samples, camera, seed, OBSERVATION_STREAM)
    return {
        t: posterior_mean(np.asarray(commanded[t]), np.asarray(v) + err[t], hand, camera, t)
        for t, v in landed.items()
    }
