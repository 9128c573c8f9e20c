"""Physics and stage options of the stacking scene, as frozen dataclasses.

The defaults are the settings measured to reproduce native MuJoCo at 1 ms (default solver) on
the onTop outcome while being cheap in MJX: a 5 ms step, Newton with 6 iterations and 4
line-search iterations, pyramidal friction cone, condim 3.  See the README ("Physics") for the
agreement figures behind each choice.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from mjxstack.errors import ConfigError
from stackfix.limits import CUBE_SIZES

SOLVERS = ("newton", "cg", "pgs")
CONES = ("pyramidal", "elliptic")
INTEGRATORS = ("euler", "implicitfast")


@dataclass(frozen=True)
class PhysicsConfig:
    """Scene geometry, contact model, solver and stage-termination options.

    Lengths in metres, times in seconds, masses in kilograms.

    Attributes
    ----------
    cube_size : float
        Edge length of every cube (the paper's 5 cm).
    cube_mass : float
        Mass of every cube.
    friction : float
        Sliding friction of cube-cube (and table-cube) contacts.  0.6 is the static and
        dynamic friction of Unity/PhysX's default material, the paper's engine.
    timestep : float
        Integration step.
    solver, iterations, ls_iterations, cone, condim, integrator
        MuJoCo solver options.
    free_base : bool
        If False, ``CubeDown`` is a static world geom resting on the table (the paper never
        moves it); if True it is a free body in contact with the table plane.
    time_limit : float
        The longest a stage may run before its outcome is read (the paper drops the next cube
        every 3 s).
    settle_lin, settle_ang : float
        The cubes are at rest when, over the settle window, none has moved faster than
        ``settle_lin`` (m/s) nor turned faster than ``settle_ang`` (rad/s) on average: within
        ``settle_lin * settle_window`` (0.5 mm) and ``settle_ang * settle_window`` (0.005 rad)
        of its pose when the window began (:func:`mjxstack.tower.step_status`).
    settle_window : float
        All cubes must be at rest for this long for the stage to count as settled.
    chunk_steps : int
        Steps simulated between two host-side checks (finished lanes are harvested and
        refilled at these boundaries; results do not depend on it for MJX).
    on_top_tol : float
        Tolerated deviation (fraction of a cube) of the vertical centre distance from one cube
        height for ``onTop``.
    upright_deg : float
        Largest tilt (degrees) of a cube's nearest-to-vertical axis for ``onTop``.
    """

    cube_size: float = 0.05
    cube_mass: float = 0.1
    friction: float = 0.6
    timestep: float = 0.005
    solver: str = "newton"
    iterations: int = 6
    ls_iterations: int = 4
    cone: str = "pyramidal"
    condim: int = 3
    integrator: str = "euler"
    free_base: bool = False
    time_limit: float = 3.0
    settle_lin: float = 5e-3
    settle_ang: float = 5e-2
    settle_window: float = 0.1
    chunk_steps: int = 16
    on_top_tol: float = 0.1
    upright_deg: float = 15.0

    def __post_init__(self) -> None:
        def positive(name: str) -> None:
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                msg = f"physics option {name}={value!r}: expected a positive finite number"
                raise ConfigError(msg)

        for name in (
            "cube_size",
            "cube_mass",
            "timestep",
            "time_limit",
            "settle_lin",
            "settle_ang",
            "settle_window",
            "on_top_tol",
            "upright_deg",
        ):
            positive(name)
        lo, hi = CUBE_SIZES
        if not lo <= self.cube_size <= hi:
            msg = f"physics option cube_size={self.cube_size!r}: expected an edge in [{lo}, {hi}] m"
            raise ConfigError(msg)
        if not (_is_number(self.friction) and math.isfinite(self.friction) and self.friction >= 0):
            msg = f"physics option friction={self.friction!r}: expected a finite number >= 0"
            raise ConfigError(msg)
        for name, allowed in (("solver", SOLVERS), ("cone", CONES), ("integrator", INTEGRATORS)):
            if getattr(self, name) not in allowed:
                msg = (
                    f"physics option {name}={getattr(self, name)!r}: expected one of "
                    f"{list(allowed)}"
                )
                raise ConfigError(msg)
        if not isinstance(self.free_base, bool):
            msg = f"physics option free_base={self.free_base!r}: expected true or false"
            raise ConfigError(msg)
        if isinstance(self.condim, bool) or self.condim not in (1, 3, 4, 6):
            msg = f"physics option condim={self.condim!r}: expected one of [1, 3, 4, 6]"
            raise ConfigError(msg)
        for name in ("iterations", "ls_iterations", "chunk_steps"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                msg = f"physics option {name}={value!r}: expected an integer >= 1"
                raise ConfigError(msg)
        if self.settle_window >= self.time_limit:
            msg = (
                f"physics option settle_window={self.settle_window!r}: expected less than "
                f"time_limit={self.time_limit!r}"
            )
            raise ConfigError(msg)

    @property
    def half(self) -> float:
        """Half the cube edge (m)."""
        return 0.5 * self.cube_size

    @property
    def max_steps(self) -> int:
        """Steps in one stage at the time limit."""
        return int(round(self.time_limit / self.timestep))

    @property
    def window_steps(self) -> int:
        """Consecutive at-rest steps needed to call a stage settled."""
        return max(1, int(round(self.settle_window / self.timestep)))

    def replace(self, **changes: object) -> PhysicsConfig:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, object]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, object]) -> PhysicsConfig:
        """The physics a mapping of option names to values describes (e.g. a manifest's),
        every value validated; a wrong one is a :class:`ConfigError` naming it."""
        if not isinstance(values, dict):
            msg = f"physics options {values!r}: expected a mapping of option names to values"
            raise ConfigError(msg)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            msg = f"unknown physics option(s) {unknown}; known: {sorted(known)}"
            raise ConfigError(msg)
        return cls(**values)  # type: ignore[arg-type]


def _is_number(value: object) -> bool:
    """Whether ``value`` is a real number (``True``/``False`` and strings are not)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def default_physics() -> PhysicsConfig:
    """The documented default physics (see :class:`PhysicsConfig`).

    A 0.05 m cube of 0.1 kg, friction 0.6, a 5 ms step of Newton's solver with 6 iterations
    and 4 line-search iterations, pyramidal cone, condim 3, a static base cube and a 3 s stage:
    the settings measured to agree with :func:`reference_physics` on the ``onTop`` outcome
    while staying cheap in MJX.

    Returns
    -------
    PhysicsConfig
        ``PhysicsConfig()``; change fields with :meth:`PhysicsConfig.replace`.

    Examples
    --------
    >>> physics = default_physics()
    >>> physics.cube_size, physics.timestep, physics.solver, physics.iterations
    (0.05, 0.005, 'newton', 6)
    >>> physics.max_steps  # 3 s of 5 ms steps per stage at most
    600
    >>> physics.replace(friction=0.4).friction
    0.4
    """
    return PhysicsConfig()


def reference_physics() -> PhysicsConfig:
    """High-fidelity settings used only to check the defaults: 1 ms, MuJoCo's default solver
    (Newton, 100 iterations, 50 line-search iterations), pyramidal cone, condim 3.

    Every other field is the default's (:func:`default_physics`), except ``chunk_steps``: 64
    steps between two host-side checks instead of 16.

    Returns
    -------
    PhysicsConfig

    Examples
    --------
    >>> ref = reference_physics()
    >>> ref.timestep, ref.iterations, ref.ls_iterations, ref.chunk_steps
    (0.001, 100, 50, 64)
    >>> ref.max_steps  # 3 s of 1 ms steps
    3000
    >>> fast = ref.replace(timestep=0.005, iterations=6, ls_iterations=4, chunk_steps=16)
    >>> fast == default_physics()
    True
    """
    return PhysicsConfig(timestep=0.001, iterations=100, ls_iterations=50, chunk_steps=64)
