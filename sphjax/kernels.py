"""Smoothing kernels W(r, h) and their radial derivatives, normalised in 2D and 3D.

Each kernel is written for one scalar distance ``r`` (vmap or broadcast it); the
scene picks a kernel per quantity (density, pressure gradient, viscosity).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable

import jax.numpy as jnp
import numpy as np

Array = jnp.ndarray


def _xp(x):
    """numpy for numpy arrays (host set-up: the wall tables, in float64, without compiling an
    op per call), jax.numpy otherwise (traced values and Python scalars, as weak types)."""
    return np if isinstance(x, np.ndarray) else jnp


@dataclasses.dataclass(frozen=True)
class Kernel:
    """A radial smoothing kernel with compact support ``support_factor * h``.

    Attributes:
      name: registry name used in configs.
      support_factor: support radius in units of the smoothing length h.
      shape: ``shape(q)`` the unnormalised profile of ``q = r / R`` (R the support
        radius), zero for ``q >= 1``.
      dshape: ``d shape / dq``.
      norm: normalisation constant per dimension, ``sigma_d`` with
        ``W = sigma_d / R**d * shape(r / R)``.
      grad_over_r_fn: optional override of ``W'(r)/r`` (used by the Müller
        viscosity kernel, which only enters through its Laplacian).
      laplacian_only: the kernel may only be used for the viscous term.
    """

    name: str
    support_factor: float
    shape: Callable[[Array], Array]
    dshape: Callable[[Array], Array]
    norm: dict
    grad_over_r_fn: Callable | None = None
    laplacian_only: bool = False

    def support(self, h: float) -> float:
        """Support radius R = support_factor * h (same units as h)."""
        return self.support_factor * h

    def w(self, r: Array, h: float, dim: int) -> Array:
        """Kernel value W(r, h) in 1/length**dim; r, h in length units."""
        R = self.support_factor * h
        return self.norm[dim] / R**dim * self.shape(r / R)

    def dw(self, r: Array, h: float, dim: int) -> Array:
        """Radial derivative dW/dr in 1/length**(dim+1)."""
        R = self.support_factor * h
        return self.norm[dim] / R ** (dim + 1) * self.dshape(r / R)

    def grad_over_r(self, r: Array, h: float, dim: int) -> Array:
        """``W'(r) / r``, finite at r = 0 for the smooth kernels.

        The gradient of W with respect to x_i for the pair displacement
        ``dx = x_i - x_j`` is ``grad_over_r(r) * dx``.
        """
        if self.grad_over_r_fn is not None:
            return self.grad_over_r_fn(r, h, dim)
        R = self.support_factor * h
        q = r / R
        return self.norm[dim] / R ** (dim + 2) * self.dshape_over_q(q)

    def dshape_over_q(self, q: Array) -> Array:
        """``shape'(q)/q`` evaluated safely at q = 0 (smooth kernels only)."""
        qs = _xp(q).maximum(q, 1e-6)
        return self.dshape(qs) / qs


def _pos(x):
    return _xp(x).maximum(x, 0.0)


# Cubic B-spline (Monaghan & Lattanzio 1985), support 2h, written in s = 2q = r/h.
def _cubic_shape(q):
    s = 2.0 * q
    return _xp(q).where(s < 1.0, 1.0 - 1.5 * s**2 + 0.75 * s**3, 0.25 * _pos(2.0 - s) ** 3)


def _cubic_dshape(q):
    s = 2.0 * q
    return 2.0 * _xp(q).where(s < 1.0, -3.0 * s + 2.25 * s**2, -0.75 * _pos(2.0 - s) ** 2)


# Quintic spline (Morris 1996), support 3h, in s = 3q = r/h.
def _quintic_shape(q):
    s = 3.0 * q
    return _pos(3.0 - s) ** 5 - 6.0 * _pos(2.0 - s) ** 5 + 15.0 * _pos(1.0 - s) ** 5


def _quintic_dshape(q):
    s = 3.0 * q
    return 3.0 * (-5.0 * _pos(3.0 - s) ** 4 + 30.0 * _pos(2.0 - s) ** 4 - 75.0 * _pos(1.0 - s) ** 4)


# Wendland C2 (Wendland 1995), support 2h, in q = r/R.
def _wendland_shape(q):
    return _pos(1.0 - q) ** 4 * (4.0 * q + 1.0)


def _wendland_dshape(q):
    return -20.0 * q * _pos(1.0 - q) ** 3


# Müller, Charypar & Gross (2003): poly6, spiky and viscosity kernels, support R.
def _poly6_shape(q):
    return _pos(1.0 - q**2) ** 3


def _poly6_dshape(q):
    return -6.0 * q * _pos(1.0 - q**2) ** 2


def _spiky_shape(q):
    return _pos(1.0 - q) ** 3


def _spiky_dshape(q):
    return -3.0 * _pos(1.0 - q) ** 2


def _viscosity_shape(q):
    xp = _xp(q)
    qs = xp.maximum(q, 1e-6)
    return xp.where(q < 1.0, -0.5 * qs**3 + qs**2 + 0.5 / qs - 1.0, 0.0)


def _viscosity_dshape(q):
    xp = _xp(q)
    qs = xp.maximum(q, 1e-6)
    return xp.where(q < 1.0, -1.5 * qs**2 + 2.0 * qs - 0.5 / qs**2, 0.0)


def _viscosity_grad_over_r(r, h, dim):
    """``W'/r`` stand-in for the Müller viscosity kernel.

    The kernel enters only through its Laplacian ``L(r) = c_d (R - r)`` with
    ``c_2 = 40/(pi R^5)`` and ``c_3 = 45/(pi R^6)`` (Müller 2003 in 3D, the
    usual 2D analogue), normalised so that ``int r^2 L dV = 2 d``.  Brookshaw's
    Laplacian uses ``-2 W'/r`` in the place of ``L``, so this returns ``-L/2``.
    """
    R = 2.0 * h
    c = 40.0 / (math.pi * R**5) if dim == 2 else 45.0 / (math.pi * R**6)
    return -0.5 * c * _pos(R - r)


CUBIC_SPLINE = Kernel("cubic_spline", 2.0, _cubic_shape, _cubic_dshape,
                      {1: 4.0 / 3.0, 2: 40.0 / (7.0 * math.pi), 3: 8.0 / math.pi})
QUINTIC_SPLINE = Kernel("quintic_spline", 3.0, _quintic_shape, _quintic_dshape,
                        {1: 3.0 / 120.0, 2: 9.0 * 7.0 / (478.0 * math.pi), 3: 27.0 / (120.0 * math.pi)})
WENDLAND_C2 = Kernel("wendland_c2", 2.0, _wendland_shape, _wendland_dshape,
                     {2: 7.0 / math.pi, 3: 21.0 / (2.0 * math.pi)})
POLY6 = Kernel("poly6", 2.0, _poly6_shape, _poly6_dshape,
               {2: 4.0 / math.pi, 3: 315.0 / (64.0 * math.pi)})
SPIKY = Kernel("spiky", 2.0, _spiky_shape, _spiky_dshape,
               {2: 10.0 / math.pi, 3: 15.0 / math.pi})
VISCOSITY = Kernel("viscosity", 2.0, _viscosity_shape, _viscosity_dshape,
                   {2: 10.0 / (3.0 * math.pi), 3: 15.0 / (2.0 * math.pi)},
                   grad_over_r_fn=_viscosity_grad_over_r, laplacian_only=True)

KERNELS = {k.name: k for k in (CUBIC_SPLINE, QUINTIC_SPLINE, WENDLAND_C2, POLY6, SPIKY, VISCOSITY)}


def get_kernel(name: str) -> Kernel:
    """Look up a kernel by its config name; raises KeyError naming the choices."""
    try:
        return KERNELS[name]
    except KeyError:
        raise KeyError(f"unknown kernel {name!r}; choose one of {sorted(KERNELS)}") from None
