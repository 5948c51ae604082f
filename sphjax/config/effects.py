"""The config sections of the effects and observers, and the rules of the effect list.

Each effect of :mod:`sphjax.effects` (and each observer of :mod:`sphjax.observers`) is built
from its own section here (the effect's ``section`` attribute names it), so adding an
effect adds its name to :data:`EFFECT_NAMES` and its section class here, and the section's
field to :class:`sphjax.config.SceneConfig` (docs/adding-an-effect.md).
"""
from __future__ import annotations

from typing import Literal, Optional, Union

from pydantic import Field, model_validator

from sphjax.config.base import Model

#: every name the ``effects`` list accepts (effects and observers)
EFFECT_NAMES = ("gravity", "pressure", "viscosity.artificial", "viscosity.laminar",
                "density_diffusion.molteni", "density_diffusion.fourtakas", "walls",
                "damping", "shifting", "impulse", "inundation", "wavemaker.piston", "wall_friction", "bodies")

#: effect -> the effect it acts through
REQUIRES = {
    "impulse": ("walls", "the impulse record needs the walls effect (it records the wall forces)"),
    "inundation": ("walls", "the inundation record needs the walls effect (it finds the ground from the walls)"),
    "wall_friction": ("walls", "the wall_friction effect needs the walls effect (it acts at the walls)"),
    "bodies": ("walls", "the bodies effect needs the walls effect (the fluid meets a body through its wall)"),
    "wavemaker.piston": ("walls", "the wavemaker.piston effect is a moving wall and needs the walls effect"),
}

#: groups of which at most one may be listed
EXCLUSIVE = ((("viscosity.artificial", "viscosity.laminar"), "choose one of viscosity.artificial and viscosity.laminar"),
             (("density_diffusion.molteni", "density_diffusion.fourtakas"), "choose one density_diffusion variant"))


def check_effects(names: list[str]) -> list[str]:
    """Validate the ``effects`` list; raises ValueError naming the problem."""
    for i, e in enumerate(names):
        if e not in EFFECT_NAMES:
            raise ValueError(f"unknown effect {e!r} (item {i}); known effects: {', '.join(EFFECT_NAMES)}")
    if len(set(names)) != len(names):
        raise ValueError("an effect is listed twice")
    for group, message in EXCLUSIVE:
        if sum(g in names for g in group) > 1:
            raise ValueError(message)
    for name, (needed, message) in REQUIRES.items():
        if name in names and needed not in names:
            raise ValueError(message)
    return names


class ArtificialViscosity(Model):
    """Monaghan's artificial viscosity: ``alpha`` the linear coefficient, ``beta`` the
    quadratic one (impacts; see :class:`sphjax.effects.viscosity.ArtificialViscosity`)."""
    alpha: float = Field(0.02, ge=0)
    beta: float = Field(0.0, ge=0)


class DensityDiffusion(Model):
    """delta-SPH density diffusion coefficient ``delta``."""
    delta: float = Field(0.1, ge=0, le=1)


class Damping(Model):
    """Sponge layer for the ``damping`` effect: strength rises from 0 at ``start`` to
    ``rate`` (1/s) at ``end`` along ``axis`` (``end`` may be below ``start``)."""
    axis: int = Field(0, ge=0, le=2)
    start: float = 0.0
    end: float = 1.0
    rate: float = Field(10.0, gt=0)

    @model_validator(mode="after")
    def _extent(self):
        if self.start == self.end:
            raise ValueError("damping zone needs start != end")
        return self


class Walls(Model):
    """The walls' boundary conditions.  ``no_slip``: the viscous term's ghosts mirror the
    whole velocity (default free slip: the normal part).  ``stagnation_continuity``: with
    continuity density, the continuity term's ghosts carry the fluid's velocity field
    extrapolated with a limited wall-normal strain rate where a particle approaches a wall
    in a stagnation flow (:func:`sphjax.effects.density.stagnation_rate`); it removes a
    first-layer pressure excess in impacts (the Buchner particle probe's plateau 0.75 ->
    0.52-0.55 for 0.54) that the wall load, and so the impulse record, does not have, and
    costs one more pair sum (docs/walls.md).  ``body_axis``: the layout of the wall terms.
    ``cull``: evaluate the wall terms only for the particles within the cutoff of some wall
    (the same results: every other particle's terms are zero)."""
    no_slip: bool = False
    stagnation_continuity: bool = False
    cull: bool = Field(True, description=(
        "evaluate the wall terms only for the particles within the cutoff (plus half the skin where "
        "walls move, sqrt(D) half skins where they are fixed) of some wall, listed at each neighbour rebuild in room for 1.5x their count at allocation "
        "plus 2 % of N (more flags a neighbour overflow, and the run is re-allocated; room for "
        "more than 40 % of N: all particles, as with false; design losses: all)"))
    body_axis: Optional[bool] = Field(None, description=(
        "hold the per-body wall terms as (B, N) arrays instead of one (N,) array per body: the "
        "same maths (float64 rollouts and gradients agree to 1e-12), reverse mode faster and the "
        "forward step slower (docs/walls.md).  None: off, except in design studies with a "
        "pathwise gradient"))


class WallFriction(Model):
    """The ``wall_friction`` effect's law of the wall (:mod:`sphjax.effects.friction`):
    ``kinematic_viscosity`` nu in m^2/s (water at 20 C: 1.0e-6) and the Nikuradse sand
    roughness ``roughness`` k_s in m (0: a smooth wall)."""
    kinematic_viscosity: float = Field(1.0e-6, gt=0)
    roughness: float = Field(0.0, ge=0)


class Shifting(Model):
    """Particle shifting for the ``shifting`` effect (Sun et al. 2017): displacement per step
    -coefficient h U dt sum_j V_j [1 + anti_clumping (W_ij/W(dx))^4] grad W_ij, capped at
    max_step lattice spacings."""
    coefficient: float = Field(4.0, ge=0, le=20.0)
    anti_clumping: float = Field(0.2, ge=0, le=1.0)
    max_step: float = Field(0.05, gt=0, le=0.5)


class Protected(Model):
    """A plan-view box (x[, y] bounds, m) marking the protected stretch of the shore."""
    lower: list[float]
    upper: list[float]


class Impulse(Model):
    """Shore-impulse record of the ``impulse`` observer (see :mod:`sphjax.observers.impulse`):
    ``bin_size`` (m, default 4 dx) of the surface bins, ``shore`` the name of the
    protected part (default: the coast), ``protected`` an optional plan-view stretch,
    ``parts`` the walls recorded on their own (binned, with their own totals and peaks):
    by default the coast, every solid and the wavemaker, plus the shore; a list of wall
    names (the shore is always added), or ``all`` for every wall including each face of
    the domain box.  The walls not recorded on their own are recorded together as one
    part named ``other`` (its total impulse and peaks, no bins), so the record still
    balances the fluid's momentum."""
    bin_size: Optional[float] = Field(None, gt=0)
    shore: Optional[str] = None
    protected: Optional[Protected] = None
    parts: Union[Literal["all"], list[str], None] = None
    still_water: Union[Literal["auto"], bool, None] = Field("auto", description=(
        "the still-water load subtracted step by step to give the dynamic load: the load of a "
        "companion run over the same horizon with the water at rest (the wave and wavemaker removed); "
        "auto: in scenes with a wave (a solitary_wave or a wavemaker); true: always; false or null: "
        "never (the dynamic load is then the whole load)"))
    filter: float = Field(0.005, ge=0, le=10.0, description=(
        "time constant (s) of the first-order low-pass filter of the dynamic and onshore forces "
        "whose peaks are reported (0: unfiltered); the raw wall force carries the acoustic noise "
        "of weak compressibility"))
    history: bool = Field(False, description=(
        "keep each step's force on each part and each frame's binned normal impulse (what a "
        "still-water companion run records)"))
    level: Optional[float] = Field(None, description=(
        "still-water level, m (default: the highest water region's level; none: the domain floor): "
        "contacts above it are booked as onshore loads"))



class Settle(Model):
    """Damped settling of the still water before a run (the ``settle`` section): the scene's
    fill with its water at rest (solitary waves flattened, no wavemaker) is run for ``time``
    s so that the particles pack to the bed and walls; the wave is then laid over the settled
    water (its crest particles from the lattice, its pressure added).  For the first
    ``quench`` s the velocities are zeroed every ``interval`` s (this takes out the lattice's
    start-up burst against the bed); for the rest they are damped at ``damping`` 1/s, by
    default twice the angular frequency of the basin's gravest seiche, 2 pi sqrt(g d) / L
    (d the deepest still water, L the water's horizontal extent), which damps that seiche
    critically: quenching alone is so overdamped that a level tilted by the start-up relaxes
    over minutes (docs/main-job.md).  Take ``time`` >= 30 / damping (about 2.5 periods of that
    seiche).  The result is cached
    (``~/.cache/sphjax/settled``).  ``time: 0`` (the default): no settling."""
    time: float = Field(0.0, ge=0, le=100.0, description="settling time, s (0: none)")
    interval: float = Field(0.01, gt=0, description="time between velocity quenches and damping updates, s")
    quench: Optional[float] = Field(None, ge=0, description="time of velocity quenching at the start, s (default: time / 10)")
    damping: Optional[float] = Field(None, ge=0, description=(
        "velocity damping after the quench, 1/s (default: 2 pi sqrt(g d) / L, the gravest seiche's critical damping)"))
    cache: bool = Field(True, description="keep the settled fill in ~/.cache/sphjax/settled")


class Inundation(Model):
    """Onshore inundation record of the ``inundation`` observer (:mod:`sphjax.observers.inundation`):
    plan-view bins of ``bin_size`` (m, default 2 dx) over the domain; per bin the largest
    water depth (the column's water volume per plan area), depth-averaged flow speed and
    momentum flux h u^2 over the run (sampled every ``interval`` s), whether it was wetted, and the run-up: the highest
    ground point touched by water within ``contact`` spacings of the ``ground`` wall
    (default: the impulse record's shore, else the coast).  ``stop_after_runup``: end the
    run (before solver.t_end) once the run-up is over, when the water's highest contact on
    the ground has stayed ``drop`` spacings below its maximum for ``hold`` s."""
    bin_size: Optional[float] = Field(None, gt=0)
    ground: Optional[str] = None
    contact: float = Field(1.5, gt=0, le=5.0, description="contact distance, lattice spacings")
    level: Optional[float] = Field(None, description="still-water level, m (default: as impulse.level)")
    interval: float = Field(0.002, gt=0, le=1.0, description=(
        "sampling interval of the flow, s (rounded to whole steps; the run-up tip too)"))
    stop_after_runup: bool = False
    drop: float = Field(2.0, gt=0, le=50.0, description="fall of the contact tip that ends the run-up, spacings")
    hold: float = Field(0.25, ge=0, le=100.0, description="how long the tip must stay fallen, s")
