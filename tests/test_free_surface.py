"""Colour function and free-surface flag (``output.fields: [colour, free_surface]``): in a
still tank the flag marks the top layer of particles and nothing in the interior, on the
floor or against the side walls (the walls' mirror lattice fills the colour there)."""
from __future__ import annotations

import numpy as np
import pytest

import sphjax
from sphjax.runner import Result
from sphjax.post.recorders import colour_field, flat_surface_colour, free_surface, surface_threshold

# one xdist worker runs the whole module, so that its module-scoped run is computed once (make test: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("free_surface")

SPACING, DEPTH, WIDTH = 0.01, 0.2, 0.4       # m: 20 layers of 40 particles


def tank_scene(**over):
    raw = {"name": "still_tank", "dim": 2, "domain": {"lower": [0.0, 0.0], "upper": [WIDTH, 0.3]},
           "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [WIDTH, DEPTH]},
                      "lattice": "square", "initial": {"type": "hydrostatic"}}],
           "particles": {"spacing": SPACING, "hdx": 1.3}, "kernels": {"default": "wendland_c2"},
           "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.fourtakas", "walls"],
           "gravity": [0.0, -9.81], "solver": {"t_end": 0.1, "frame_interval": 0.05},
           "output": {"fields": ["colour", "free_surface"]}}
    raw.update(over)
    return sphjax.build_scene(sphjax.parse_config(raw))


def layers(y):
    """Layer index from the top (0 = top layer) of particles at heights y."""
    return np.round((DEPTH - 0.5 * SPACING - y) / SPACING).astype(int)


def test_initial_lattice_colour_is_one_inside_and_at_walls_about_half_on_top():
    scene = tank_scene()
    x = scene.initial_position
    c = colour_field(scene, x, scene.initial_density)
    layer = layers(x[:, 1])
    interior = layer >= 3
    # interior, floor and side-wall particles: the wall ghosts complete the kernel
    assert np.abs(c[interior] - 1.0).max() < 0.03, c[interior].min()
    # the top layer matches the flat-surface value the threshold is built from
    np.testing.assert_allclose(np.median(c[layer == 0]), flat_surface_colour(scene), atol=0.02)
    assert np.all(c[layer >= 1] > surface_threshold(scene) + 0.05)
    assert np.all(c[layer == 0] < surface_threshold(scene) - 0.05)


@pytest.fixture(scope="module")
def still_tank():
    scene = tank_scene()
    return scene, sphjax.run(scene)


def test_still_tank_flags_the_top_layer_only(still_tank):
    scene, result = still_tank
    ds = result.to_xarray()
    assert {"colour", "free_surface"} <= set(ds.data_vars)
    assert ds["free_surface"].dims == ("time", "particle")
    last = ds.isel(time=-1)
    y = last["position"].values[:, 1]
    flag = last["free_surface"].values.astype(bool)
    layer = layers(scene.initial_position[:, 1])           # the water is at rest: layers keep their particles
    assert np.abs(y - scene.initial_position[:, 1]).max() < 0.3 * SPACING
    top = flag[layer == 0].mean()
    second = flag[layer == 1].mean()
    interior = flag[layer >= 2].mean()
    c = last["colour"].values
    print(f"flagged: top layer {top:.3f}, second {second:.3f}, interior {interior:.4f}; colour medians "
          f"{[round(float(np.median(c[layer == k])), 3) for k in range(4)]}, threshold {surface_threshold(scene):.3f}")
    assert top == 1.0
    assert second < 0.1
    assert interior == 0.0
    np.testing.assert_array_equal(flag, free_surface(last["colour"].values, surface_threshold(scene)))


def test_fields_are_not_written_unless_asked_for(still_tank):
    _, result = still_tank
    plain = Result(scene=tank_scene(output={}), frames=result.frames, stats=result.stats)
    ds = plain.to_xarray()
    assert "colour" not in ds and "free_surface" not in ds
