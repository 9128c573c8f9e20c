"""mjxstack: MuJoCo MJX simulation of cube stacking (single stacks and towers).

Importing the package is cheap: JAX and MJX load only when an MJX simulation is asked for, so
tools that read data sets (``stackfix``) do not pay for them.
"""

from mjxstack import gl as _gl  # noqa: F401 - first: the OpenGL platform before mujoco loads
from mjxstack.config import PhysicsConfig, default_physics, reference_physics
from mjxstack.dataset import (
    DatasetWriter,
    identity_sha256,
    package_versions,
    read_dataset,
    read_manifest,
)
from mjxstack.errors import ConfigError, DatasetBusyError, DatasetError, ParamsError, SimError
from mjxstack.experiments import EXPERIMENTS, Experiment, experiment
from mjxstack.params import params_from_frame, read_params
from mjxstack.progress import rollout_progress
from mjxstack.resim import resimulate
from mjxstack.sampling import TruncNormal, Uniform, parse_dist
from mjxstack.simulate import BACKENDS, simulate

__all__ = [
    "BACKENDS",
    "EXPERIMENTS",
    "ConfigError",
    "DatasetBusyError",
    "DatasetError",
    "DatasetWriter",
    "Experiment",
    "ParamsError",
    "PhysicsConfig",
    "SimError",
    "TruncNormal",
    "Uniform",
    "default_physics",
    "experiment",
    "identity_sha256",
    "package_versions",
    "params_from_frame",
    "parse_dist",
    "read_dataset",
    "read_manifest",
    "read_params",
    "reference_physics",
    "resimulate",
    "rollout_progress",
    "simulate",
]
