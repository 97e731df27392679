"""Voronoi-cell maps: the raster partition and the drawn images."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from neurorl.robot import OccupancyMap, circular_maze, circular_maze_map
from neurorl.robot.drawing import draw_state_path, draw_voronoi_map, voronoi_raster


def test_raster_is_the_nearest_centre_partition() -> None:
    centres = np.array([[0.0, 0.0], [1.0, 0.0]])
    raster = voronoi_raster(centres, (-0.5, 1.5, -0.5, 0.5), 0.1)
    assert raster.shape == (10, 20)
    # x = -0.45 ... 1.45: the first 10 columns (x < 0.5) belong to cell 0
    assert np.all(raster[:, :10] == 0) and np.all(raster[:, 10:] == 1)


def test_raster_clipped_to_free_space() -> None:
    # a 4x4 map of 1 m pixels: the top row occupied (0), the rest free (254)
    image = np.full((4, 4), 254, dtype=np.uint8)
    image[0] = 0
    occupancy = OccupancyMap(image=image, resolution=1.0, origin=(0.0, 0.0))
    raster = voronoi_raster(np.array([[1.0, 1.0]]), (0.0, 4.0, 0.0, 4.0), 0.5, occupancy)
    assert np.all(raster[:2] == -1)  # y in (3, 4): the occupied top row
    assert np.all(raster[2:] == 0)


def test_draw_voronoi_map_colours_cells(tmp_path: Path) -> None:
    mdp = circular_maze("stochastic")
    assert mdp.state_coords is not None
    fig, ax = plt.subplots()
    values = np.arange(36, dtype=float)
    image = draw_voronoi_map(
        ax,
        mdp.state_coords,
        values,
        occupancy_map=circular_maze_map(),
        state_labels=True,
        markers={35: "green", 22: "purple"},
        colorbar_label="state id",
    )
    assert image is not None
    field = np.ma.getdata(image.get_array())
    mask = np.ma.getmaskarray(image.get_array())
    # every state's cell appears, with its own value, and the outside is masked
    assert set(np.unique(field[~mask]).astype(int)) == set(range(36))
    assert mask.any()
    line = draw_state_path(ax, mdp.state_coords, [35, 28, 26])
    np.testing.assert_allclose(line.get_xdata(), mdp.state_coords[[35, 28, 26], 0])
    fig.savefig(tmp_path / "map.png")
    assert (tmp_path / "map.png").stat().st_size > 1000
    plt.close(fig)
    with pytest.raises(ValueError, match="values has shape"):
        draw_voronoi_map(ax, mdp.state_coords, np.zeros(3))


def test_circular_arena_registration_formula(tmp_path: Path) -> None:
    from neurorl.robot import circular_arena_map

    raw = np.full((4, 6), 205, dtype=np.uint8)
    raw[1, 2] = 0  # wall pixels: rows 1, 3; columns 2, 4 -> mean (2, 3)
    raw[3, 4] = 0
    pgm = tmp_path / "arena.pgm"
    pgm.write_bytes(b"P5\n6 4\n255\n" + raw.tobytes())
    arena = circular_arena_map(pgm, scale=0.5, offset=(1.0, -1.0))
    # the reference places raw pixel (i, j) at x = (i - 2) * 0.5 + 1, y = (j - 3) * 0.5 - 1
    for i, j in ((1, 2), (3, 4)):
        x, y = (i - 2) * 0.5 + 1.0, (j - 3) * 0.5 - 1.0
        row, col = arena.world_to_pixel(np.array([[x, y]]))[0]
        assert arena.image[row, col] == 0
    assert arena.image.shape == (6, 4)
    assert np.count_nonzero(arena.image == 0) == 2
