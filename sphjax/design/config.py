"""The config of a design study: which solid is designed and by which variables, the loss,
the constraints, the optimiser and how the gradient is taken."""
from __future__ import annotations

from typing import Literal, Optional, Union

from pydantic import Field, model_validator

from sphjax.config.base import Model


class Bounds(Model):
    """A design variable's bounds (a number, or one per component)."""
    lower: Union[float, list[float]]
    upper: Union[float, list[float]]


class LossConfig(Model):
    """``kind``: total, peak or protected shore impulse (``impulse.protected``); ``part``:
    which wall part (default the scene's shore); ``material_weight``: cost per m^2 (2D)
    or m^3 (3D) of structure, in units of the initial loss; ``normalise``: divide the
    impulse by its value for the initial design, so the loss starts at 1."""
    kind: Literal["total", "peak", "protected"] = "total"
    part: Optional[str] = None
    material_weight: float = Field(0.0, ge=0)
    normalise: bool = True


class Zone(Model):
    """A plan-view box, [x] or [x, y] bounds in m."""
    lower: list[float]
    upper: list[float]


class Constraints(Model):
    """``method``: ``projection`` (bounds clipped, budget met by scaling the structure's
    size variables, 2D keep-out/wet rules met by moving it; with ``slide`` the gradient
    is also projected onto the budget while it binds) or ``penalty``
    (``penalty_weight`` x squared violation, relative to the budget or the zone size)."""
    method: Literal["projection", "penalty"] = "projection"
    penalty_weight: float = Field(100.0, gt=0)
    budget: Optional[float] = Field(None, gt=0, description="largest section area (2D, m^2) or volume (3D, m^3)")
    keep_out: list[Zone] = []
    in_water: bool = True
    slide: bool = Field(False, description="projection: while the budget binds, drop the gradient's component "
                                           "that would spend more material (in the optimiser's coordinates), so "
                                           "the optimiser trades one size for another along the budget instead "
                                           "of pushing into it and being scaled back")


class OptimizerConfig(Model):
    name: str = "adam"
    learning_rate: float = Field(0.01, gt=0)
    options: dict = {}
    clip: Optional[float] = Field(None, gt=0, description="clip updates by this global gradient norm")
    normalise: bool = Field(False, description="optimise in coordinates scaled to each variable's bound range, "
                                               "u = (v - lower) / (upper - lower), so that one learning rate "
                                               "suits variables of different units (a step of learning_rate "
                                               "is that fraction of the range for Adam)")


class Smoothing(Model):
    """How the design gradient is taken.  ``members``, ``sigma``, ``seed``: the loss is
    the mean over ``members`` rollouts with initial positions jittered by ``sigma``
    lattice spacings (fixed draws: common random numbers).  ``gradient``: ``pathwise``
    (reverse mode through the rollout; with ``truncate``, the gradient through the
    fluid state is stopped every ``truncate`` frames) or ``finite_difference`` (central
    differences of that ensemble loss, a step of ``step`` x each variable's bound range,
    one-sided at a bound: forward rollouts only, (2 P + 1) x members of them for P
    variable components; the material and penalty terms keep their exact gradients).
    ``batch``: how many of those 2 P + 1 points are evaluated together (vmapped); None,
    the default, evaluates all of them in one vmapped call, 1 one after another in a
    compiled loop (``jax.lax.map``: one rollout's compile and memory, 2 P + 1 times its
    run time), which is what a large 3D scene on a CPU needs (README).  Measured on the 2D flume (README, gradient_remedy.py): at
    1,288 steps reverse-mode gradients of single rollouts are 0.4-12 % of the smoothed
    slope and disagree in sign, truncated ones 1-12 %; central differences of single
    jittered rollouts have its sign in every draw and lie within a factor 1.6 of it (at
    2,576 steps: reverse mode -395, +990, -30; 10 % differences CV 0.21, 8/8 signs)."""
    members: int = Field(1, ge=1, le=64)
    sigma: float = Field(0.05, ge=0, le=0.5, description="position jitter, lattice spacings")
    seed: int = 0
    gradient: Literal["pathwise", "finite_difference"] = "pathwise"
    step: float = Field(0.1, gt=0, le=0.5, description="finite-difference step, fraction of the bound range")
    truncate: Optional[int] = Field(None, ge=1, description="pathwise: frames per gradient window")
    batch: Optional[int] = Field(None, ge=1, description="finite_difference: points per vmapped call "
                                 "(None: all at once; 1: one after another)")

    @model_validator(mode="after")
    def _truncate_is_pathwise(self):
        if self.truncate is not None and self.gradient != "pathwise":
            raise ValueError("truncate applies to the pathwise gradient only")
        if self.batch is not None and self.gradient != "finite_difference":
            raise ValueError("batch applies to the finite_difference gradient only")
        return self


class Parallel(Model):
    """Where a study's independent rollouts run (:mod:`sphjax.parallel`).  ``members_axis``:
    ``none``, vmapped on one device; ``devices``, laid out on a ``members`` mesh axis over
    ``devices`` devices (default: all that JAX sees, every process's under
    ``jax.distributed``): the 2 P + 1 finite-difference points of a ``finite_difference``
    gradient, or the ensemble members of a ``pathwise`` one, one share per device.  On one
    CPU the devices are made with ``XLA_FLAGS=--xla_force_host_platform_device_count=N``."""
    members_axis: Literal["none", "devices"] = "none"
    devices: Optional[int] = Field(None, ge=1, description="how many devices (default: every one)")


class DesignConfig(Model):
    """A design study: the ``scene`` file (relative to the study's, with ``set`` overrides),
    the ``structure`` (a solid of it) and its ``variables`` (SDF parameters, with bounds),
    the ``loss``, ``constraints``, ``optimizer``, ``smoothing``, ``parallel`` and
    ``iterations``."""
    scene: str
    set: list[str] = []
    structure: str
    variables: dict[str, Bounds] = Field(min_length=1)
    loss: LossConfig = LossConfig()
    constraints: Constraints = Constraints()
    optimizer: OptimizerConfig = OptimizerConfig()
    smoothing: Smoothing = Smoothing()
    parallel: Parallel = Parallel()
    iterations: int = Field(20, ge=1)
