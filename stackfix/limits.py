"""The limits of a tower, written once for the simulator, the models and the command line
(standard library only, so every package imports them without loading MuJoCo or numpy)."""

from __future__ import annotations

__all__ = ["CUBE_SIZES", "MAX_CUBES"]

#: The tallest tower simulated, learned or answered (upper cubes, ``CubeDown`` not counted).
#: Measured (native MuJoCo, 100 towers of cubes centred within 1 mm, dropped from 5-6 mm): all
#: stand up to 10 cubes, 99 of 100 at 11, 66 at 12, none at 16: the soft contacts let taller
#: towers lean until they fall, which real cubes would not, so taller towers are refused rather
#: than simulated wrongly.
MAX_CUBES = 10

#: The edge of a cube (m), smallest and largest: the cubes a scene may have.
CUBE_SIZES = (0.01, 0.2)
