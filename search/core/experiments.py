"""The experiments a model is learned for, as the simulator defines them: one registry
(:mod:`mjxstack.experiments`) for simulation and models, one default, one wording of a refusal.
"""

from __future__ import annotations

from search.core.errors import InputError

__all__ = ["DEFAULT_EXPERIMENT", "experiment_of"]

#: The experiment a configuration, a selection or a command means when none is named: the
#: paper's first (single stack).
DEFAULT_EXPERIMENT = "e1"


def experiment_of(name: str, cubes: int | None = None):
    """The experiment ``name`` of :mod:`mjxstack.experiments`, for towers of ``cubes`` upper
    cubes (None: the experiment's own height).

    Raises
    ------
    InputError
        An unknown experiment, or a height that is not a whole number of cubes.

    Examples
    --------
    >>> experiment_of("e2", 4).n_cubes
    4
    >>> experiment_of("e3")
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: unknown experiment 'e3'; known: ['e1', 'e2']
    """
    from mjxstack.errors import ConfigError
    from mjxstack.experiments import experiment

    if cubes is not None and (isinstance(cubes, bool) or not isinstance(cubes, int)):
        msg = f"cubes must be a whole number of cubes or None, got {cubes!r}"
        raise InputError(msg)
    try:
        return experiment(name, cubes)
    except ConfigError as exc:
        raise InputError(str(exc)) from None
