"""Terrains: configured features, MuJoCo grid convention, the uneven-landing rock."""

import mujoco
import numpy as np
import pytest

from spibot.config import ConfigError
from spibot.world.deck_motion import SEA_STATES
from spibot.world.terrain import (
    TERRAIN_KINDS,
    TERRAINS,
    BumpParams,
    add_bump,
    make_terrain,
    resting_tilt_rad,
    terrain_params,
)

SMALL = {"size_m": (3.0, 3.0)}


@pytest.mark.parametrize("kind", TERRAIN_KINDS)
def test_every_kind_builds_reproducibly_with_contact_values(kind):
    a = make_terrain(terrain_params(kind, **SMALL), 5)
    b = make_terrain(terrain_params(kind, **SMALL), 5)
    np.testing.assert_array_equal(a.heights, b.heights)
    assert a.heights.shape == (301, 301)
    assert a.half_x == pytest.approx(1.5)
    assert abs(float(a.height_at(0.0, 0.0))) < 0.05  # work area at z ~ 0
    data = a.mujoco_data()
    assert data.min() == 0.0 and data.max() <= 1.0
    c = TERRAINS[kind].contact
    assert c.solref[0] >= 0.004  # >= 2 x the 2 ms timestep, MuJoCo stability rule
    assert 0.0 < c.solimp[0] <= c.solimp[1] < 1.0


def test_contact_choices_grass_soft_and_grippy_ship_deck_non_skid():
    contacts = [t.contact for t in TERRAINS.values()]
    assert TERRAINS["grass"].contact.friction[0] == max(c.friction[0] for c in contacts)
    assert TERRAINS["grass"].contact.solref[0] == max(c.solref[0] for c in contacts)
    assert 0.6 <= TERRAINS["ship_deck"].contact.friction[0] <= 0.8


@pytest.mark.parametrize("kind", TERRAIN_KINDS)
def test_every_kind_declares_colour_and_motion(kind):
    terrain = TERRAINS[kind]
    assert terrain.params().kind == kind
    rgba = [float(v) for v in terrain.colour_rgba.split()]
    assert len(rgba) == 4 and all(0.0 <= v <= 1.0 for v in rgba)
    assert terrain.motion in SEA_STATES


def test_moving_kinds_are_the_water_borne_ones():
    moving = {k for k, t in TERRAINS.items() if t.motion != "SS0"}
    assert moving == {"pontoon", "ship_deck"}


def test_unknown_kind_and_foreign_fields_are_rejected():
    with pytest.raises(ConfigError, match="grass"):
        terrain_params("moon")
    with pytest.raises(ValueError):
        terrain_params("grass", mat_size_m=(1.0, 1.0))  # a coastal_mats field


def test_grid_convention_matches_mujoco():
    hf = make_terrain(terrain_params("grass", size_m=(1.0, 0.6), cell_m=0.02), 1)
    rx, ry, rz, base = hf.mujoco_size()
    xml = f"""<mujoco><asset><hfield name="h" nrow="{hf.nrow}" ncol="{hf.ncol}"
      size="{rx} {ry} {rz} {base}"/></asset><worldbody>
      <geom type="hfield" hfield="h" pos="0 0 {hf.base_height}"/></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    model.hfield_data[:] = hf.mujoco_data().ravel()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(0)
    for x, y in rng.uniform([-0.45, -0.25], [0.45, 0.25], (20, 2)):
        geomid = np.zeros(1, np.int32)
        dist = mujoco.mj_ray(
            model, data, np.array([x, y, 1.0]), np.array([0, 0, -1.0]), None, 1, -1, geomid
        )
        # MuJoCo uses triangles, we interpolate bilinearly: equal within a fraction of a mm.
        assert 1.0 - dist == pytest.approx(float(hf.height_at(x, y)), abs=1e-3)


def test_flat_is_flat():
    hf = make_terrain(terrain_params("flat", **SMALL), 0)
    assert np.all(hf.heights == 0.0)
    assert resting_tilt_rad(hf, 0.3, -0.2, 1.0) == 0.0


def test_grass_bumps_are_centimetres_at_decimetre_wavelengths():
    p = terrain_params("grass", grass_undulation_rms_m=0.0, **SMALL)
    h = make_terrain(p, 2).heights
    assert h.std() == pytest.approx(p.grass_bump_rms_m, rel=0.05)
    assert 0.01 <= np.percentile(np.abs(h), 99.5) <= 0.035  # bumps of 1-3 cm
    # 2D spectrum: energy at wavelengths of 10-30 cm (isotropic, so not a 1D cut).
    power = np.abs(np.fft.fft2(h - h.mean())) ** 2
    ky = np.fft.fftfreq(h.shape[0], d=p.cell_m)
    kx = np.fft.fftfreq(h.shape[1], d=p.cell_m)
    k = np.hypot(ky[:, None], kx[None, :])
    in_band = (k >= 1 / 0.31) & (k <= 1 / 0.099)
    assert power[in_band].sum() / power.sum() > 0.95


def test_coastal_mats_have_raised_edges_gaps_and_small_tilts():
    p = terrain_params("coastal_mats", size_m=(4.0, 4.0))
    hf = make_terrain(p, 3)
    labels = hf.labels
    sand_fraction = np.mean(labels == 0)
    # Gaps of 2-8 cm between 1 m mats: 4-15 % of the area is bare sand.
    assert 0.03 <= sand_fraction <= 0.2
    # Step at every mat edge: mat cell next to a sand cell along x.
    h = hf.heights
    edge = labels[:, 1:] != labels[:, :-1]
    steps = np.abs(h[:, 1:] - h[:, :-1])[edge]
    assert steps.size > 100
    assert 0.01 <= np.median(steps) <= 0.05  # a few cm
    assert np.percentile(steps, 99) < 0.08
    # Inside a mat: smooth (no steps) and tilted by at most a few degrees.
    inner = (labels[:, 1:] == 1) & (labels[:, :-1] == 1)
    slopes = np.abs(h[:, 1:] - h[:, :-1])[inner] / p.cell_m
    assert np.percentile(slopes, 99) < np.tan(np.deg2rad(6.0))


def test_pontoon_has_seams_at_plank_pitch():
    p = terrain_params("pontoon", plank_height_std_m=0.0, **SMALL)
    column = make_terrain(p, 1).heights[:, 150]
    seams = np.flatnonzero(column < column.max() - p.seam_depth_m / 2)
    spacing = np.diff(seams) * p.cell_m
    assert np.median(spacing) == pytest.approx(p.plank_width_m, abs=p.cell_m)
    assert np.ptp(column) == pytest.approx(p.seam_depth_m)


def test_ship_deck_camber_and_dents_are_small():
    hf = make_terrain(terrain_params("ship_deck", **SMALL), 1)
    assert np.ptp(hf.heights) < 0.04
    assert np.rad2deg(resting_tilt_rad(hf, 0.5, 0.5, 0.3)) < 2.0


def test_bump_under_landing_point_tilts_robot_beyond_threshold():
    hf = make_terrain(terrain_params("grass", **SMALL), 4)
    bump = BumpParams()
    landing = (0.8, -0.2)
    rocky = add_bump(hf, landing[0] + bump.offset_m, landing[1], bump)
    top = float(rocky.height_at(landing[0] + bump.offset_m, landing[1]))
    ground = float(hf.height_at(landing[0] + bump.offset_m, landing[1]))
    assert top - ground == pytest.approx(bump.height_m, abs=1e-6)
    assert np.sum(rocky.labels == 2) > 0
    for yaw in np.linspace(0.0, np.pi, 5):
        assert np.rad2deg(resting_tilt_rad(rocky, *landing, yaw)) > 30.0
        # Without the rock the same spot is nearly level.
        assert np.rad2deg(resting_tilt_rad(hf, *landing, yaw)) < 8.0
    # Away from the rock the heightfield is unchanged.
    np.testing.assert_array_equal(rocky.height_at(-0.8, 0.5), hf.height_at(-0.8, 0.5))


def test_height_at_is_exact_on_nodes():
    hf = make_terrain(terrain_params("grass", **SMALL), 6)
    xs, ys = hf.coords()
    assert float(hf.height_at(xs[37], ys[120])) == pytest.approx(hf.heights[120, 37])
