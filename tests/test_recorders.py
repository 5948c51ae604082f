"""Host-side recorders on synthetic particle sets: front and column height ignore spray,
the pressure probe is exact for a uniform field, reads the wall value of a hydrostatic
lattice to within the kernel's first-order bias, and reads 0 when dry."""
from __future__ import annotations

import numpy as np

from sphjax.post.recorders import column_height, probe_pressure, surge_front

DX = 0.01
H = 1.3 * DX


def _column(width=0.4, height=0.8):
    xs = np.arange(0.5 * DX, width, DX)
    ys = np.arange(0.5 * DX, height, DX)
    return np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)


def test_front_and_height_of_a_column_ignore_spray():
    x = _column()
    spray = np.array([[0.9, 0.005], [0.02, 1.5]])      # a drop ahead on the floor, one above the column
    frames = np.concatenate([x, spray])[None]
    np.testing.assert_allclose(surge_front(frames, DX), [0.4], atol=1e-9)
    np.testing.assert_allclose(column_height(frames, DX), [0.8], atol=1e-9)


def test_probe_uniform_and_dry():
    x = _column()
    n = x.shape[0]
    frames = {"position": x[None], "pressure": np.full((1, n), 1234.0), "density": np.full((1, n), 1000.0)}
    mass = 1000.0 * DX**2
    np.testing.assert_allclose(probe_pressure(frames, [0.4, 0.3], H, mass=mass), [1234.0], rtol=1e-12)
    assert probe_pressure(frames, [0.6, 0.3], H, mass=mass)[0] == 0.0


def test_probe_hydrostatic_wall_value():
    x = _column()
    n = x.shape[0]
    rho, g, depth = 1000.0, 9.81, 0.8
    p = rho * g * (depth - x[:, 1])
    frames = {"position": x[None], "pressure": p[None], "density": np.full((1, n), rho)}
    got = probe_pressure(frames, [0.0, 0.2 * depth], H, mass=rho * DX**2)[0]
    # linear in y, so the vertical first moment cancels; the wall (x = 0) does not bias p(y)
    np.testing.assert_allclose(got, rho * g * 0.8 * depth, rtol=1e-3)


def test_surface_elevation_of_a_lattice_wave_is_its_smoothed_profile():
    """A square lattice under eta(x) = A cos(kx) (each column's particles holding dx^2) reads
    back as eta smoothed by the Gaussian, A exp(-(k sigma)^2 / 2) cos(kx), within the
    lattice's staircase error; the Gaussian's cut-off at 7 sigma (chunked sum) matches the
    dense sum to round-off."""
    from sphjax.post.recorders import _gaussian_sum, surface_elevation
    dx, depth, amp, length = 0.01, 0.5, 0.05, 4.0
    k = 2 * np.pi / length
    xs = np.arange(0.5 * dx, length, dx)
    cols = [np.column_stack([np.full(n, xi), (np.arange(n) + 0.5) * dx])
            for xi in xs for n in [int(round((depth + amp * np.cos(k * xi)) / dx))]]
    pos = np.concatenate(cols)
    x = np.linspace(0.0, length, 401)
    sigma = 8 * dx
    eta = surface_elevation(pos, dx, x, depth, bounds=(0.0, length))
    expected = amp * np.exp(-0.5 * (k * sigma) ** 2) * np.cos(k * x)
    assert np.max(np.abs(eta - expected)) < 0.05 * amp
    w = np.random.default_rng(1).uniform(0.5, 1.5, pos.shape[0])
    dense = np.exp(-0.5 * ((x[:, None] - pos[None, :, 0]) / sigma) ** 2) @ w / (np.sqrt(2 * np.pi) * sigma)
    np.testing.assert_allclose(_gaussian_sum(x, pos[:, 0], w, sigma, chunk=37), dense, rtol=1e-9, atol=1e-12)
