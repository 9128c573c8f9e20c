"""mjxstack inside a JAX program: a script that runs JAX computations of its own before its
first MJX simulation, with every core allowed, must not hang (an XLA CPU client started
before mjxstack could set its flags deadlocked MJX on some JAX releases)."""

import os
import subprocess
import sys

import pytest

SCRIPT = r"""
import sys
if sys.argv[1] == "jax-first":
    import jax, jax.numpy as jnp
    jnp.ones(3).block_until_ready()
    import mjxstack
else:
    import mjxstack
    import jax, jax.numpy as jnp
    jnp.ones(3).block_until_ready()
float(jnp.sum(jnp.arange(10.0) ** 2))  # the script's own work
from mjxstack.experiments import experiment
params = experiment("e2", n_cubes=2).sample(5, 0, 96)
frame = mjxstack.simulate(params, mjxstack.PhysicsConfig(), backend="mjx", batch=64)
print("onTop_2", int((frame["onTop_2"] == 1).sum()), "of", len(frame))
"""

# Generous: a cold compile cache compiles two stage models here (~1 min on 2 cores).
LIMIT_S = 600


@pytest.mark.parametrize("order", ["jax-first", "mjxstack-first"])
def test_mjx_runs_after_the_programs_own_jax_work_on_every_core(order):
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAX_PLATFORMS")}
    try:
        out = subprocess.run(
            [sys.executable, "-c", SCRIPT, order],
            capture_output=True,
            text=True,
            timeout=LIMIT_S,
            env=env,  # not pinned: the child may use every core this test may
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"MJX hung for {LIMIT_S} s after the script's own JAX work ({order})")
    assert out.returncode == 0, out.stderr[-2000:]
    assert "onTop_2" in out.stdout and "of 96" in out.stdout, out.stdout
