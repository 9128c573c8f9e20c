"""The stacking scene: a table plane, ``CubeDown`` and ``k`` upper cubes, as MJCF.

Contacts exist only where the physics of a standing tower needs them: between each upper cube
and the cube directly below it (and table-``CubeDown`` when the base is a free body).  Every
other geom has ``contype = conaffinity = 0``.  MJX reserves contacts for every candidate pair at
every step, so pruning the pairs is what keeps a tower cheap; a cube that leaves the tower has
failed the experiment anyway, so it may fall through the table.

Generalised coordinates: with a static base, ``qpos`` holds 7 numbers per upper cube
(x, y, z, qw, qx, qy, qz) in stacking order; with a free base, ``CubeDown``'s 7 come first.
``qvel`` holds 6 per free body (world linear velocity, local angular velocity).
"""

from __future__ import annotations

import functools

import mujoco

from mjxstack.config import PhysicsConfig


def cube_name(j: int) -> str:
    """Geom/body name of cube ``j`` (0 is ``CubeDown``)."""
    return "CubeDown" if j == 0 else f"CubeUp{j}"


def scene_xml(n_upper: int, physics: PhysicsConfig) -> str:
    """MJCF text of the scene with ``n_upper`` dynamic upper cubes (all parked at the origin)."""
    if n_upper < 1:
        msg = f"n_upper={n_upper!r}: expected an integer >= 1"
        raise ValueError(msg)
    h = physics.half
    f = physics.friction
    friction = f"{f} 0.005 0.0001"
    pair_friction = f"{f} {f} 0.005 0.0001 0.0001"
    shape = f'type="box" size="{h} {h} {h}"'
    box = f'{shape} mass="{physics.cube_mass}"'
    solver = {"newton": "Newton", "cg": "CG", "pgs": "PGS"}[physics.solver]
    integrator = {"euler": "Euler", "implicitfast": "implicitfast"}[physics.integrator]
    no_contact = 'contype="0" conaffinity="0"'
    lines = [
        '<mujoco model="cube_stack">',
        f'  <option timestep="{physics.timestep}" solver="{solver}"'
        f' iterations="{physics.iterations}" ls_iterations="{physics.ls_iterations}"'
        f' cone="{physics.cone}" integrator="{integrator}"/>',
        "  <worldbody>",
        f'    <geom name="table" type="plane" size="1 1 0.01" {no_contact} friction="{friction}"/>',
    ]
    if physics.free_base:
        lines += [
            f'    <body name="{cube_name(0)}" pos="0 0 {h}">',
            "      <freejoint/>",
            f'      <geom name="{cube_name(0)}" {box} {no_contact} friction="{friction}"/>',
            "    </body>",
        ]
    else:
        lines.append(
            f'    <geom name="{cube_name(0)}" {shape} pos="0 0 {h}" {no_contact}'
            f' friction="{friction}"/>'
        )
    for j in range(1, n_upper + 1):
        lines += [
            f'    <body name="{cube_name(j)}" pos="0 0 {(2 * j + 1) * h}">',
            "      <freejoint/>",
            f'      <geom name="{cube_name(j)}" {box} {no_contact} friction="{friction}"/>',
            "    </body>",
        ]
    lines += ["  </worldbody>", "  <contact>"]
    if physics.free_base:
        lines.append(
            f'    <pair geom1="table" geom2="{cube_name(0)}" condim="{physics.condim}"'
            f' friction="{pair_friction}"/>'
        )
    for j in range(1, n_upper + 1):
        lines.append(
            f'    <pair geom1="{cube_name(j - 1)}" geom2="{cube_name(j)}"'
            f' condim="{physics.condim}" friction="{pair_friction}"/>'
        )
    lines += ["  </contact>", "</mujoco>"]
    return "\n".join(lines)


@functools.lru_cache(maxsize=32)
def build_model(n_upper: int, physics: PhysicsConfig) -> mujoco.MjModel:
    """Compiled native model of the scene (cached per cube count and physics)."""
    return mujoco.MjModel.from_xml_string(scene_xml(n_upper, physics))
