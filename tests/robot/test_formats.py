"""Loaders of the robot data formats: shipped totals and malformed-file errors."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from neurorl.data import data_path
from neurorl.robot import (
    RobotDataError,
    load_cell_radius,
    load_goal_changes,
    load_key_states,
    load_pose_log,
    load_realistic_world,
    load_ros_map,
    load_state_coords,
    load_transition_counts,
    load_transition_table,
    load_voronoi_centres,
    read_pgm,
)

MASSI = ("Massi2022",)
REAL = ("combining_MB_MF_replay",)


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def raises_at(path: Path, line: int | None, pattern: str) -> Any:
    where = re.escape(f"{path}:{line}:") if line is not None else re.escape(f"{path}:")
    return pytest.raises(RobotDataError, match=where + ".*" + pattern)


# ------------------------------------------------------------------ shipped files
def test_circular_counts_totals() -> None:
    counts = load_transition_counts(data_path(*MASSI, "transitions.txt"))
    assert counts.counts.shape == (45, 8, 45)
    assert counts.total == 6836
    assert counts.n_entries == 1081
    assert counts.skipped_lines == (1082,)  # the truncated "31"
    assert counts.counts[:36, :, :36].sum() == 5501
    assert counts.counts.max() == 31 and counts.counts[counts.counts > 0].min() == 1


def test_circular_tables_have_every_triple() -> None:
    for world in ("stochastic", "deterministic"):
        table = load_transition_table(data_path(*MASSI, f"transitions_{world}.txt"), n_states=36)
        assert table.shape == (36, 8, 36)
        sums = table.sum(axis=-1)
        assert np.count_nonzero(sums) == 286
        np.testing.assert_allclose(sums[sums > 0], 1.0, atol=1e-12)
    lines = data_path(*MASSI, "transitions_stochastic.txt").read_text().splitlines()
    assert len(lines) == 36 * 8 * 36


def test_state_coords() -> None:
    coords = load_state_coords(data_path(*MASSI, "state_coords_derived.csv"))
    assert coords.shape == (36, 2)
    np.testing.assert_allclose(coords[0], [0.00320002, 0.0059351])
    assert np.linalg.norm(coords, axis=1).max() < 1.4  # arena radius about 1.3 m


def test_realistic_world_totals() -> None:
    world = load_realistic_world(data_path(*REAL, "realisticWorld"))
    assert world.counts.shape == (38, 8, 38)
    assert world.n_records == 793
    assert world.total == 5357
    assert world.duplicates == ((32, 4, 14),)
    assert world.counts[32, 4, 14] == 10
    assert np.all(world.counts.sum(axis=-1) > 0)  # every (s, a) has a successor
    successors = np.count_nonzero(world.counts, axis=-1)
    assert successors.max() == 6
    assert successors.mean() == pytest.approx(2.6, abs=0.05)


def test_key_states_and_goals() -> None:
    keys = load_key_states(data_path(*REAL, "keyStates.txt"), n_states=38)
    assert keys.departures == (0, 32)
    assert (keys.goal_state, keys.goal_value) == (18, 1.0)
    assert keys.new_goals == ((1601, 34, 1.0),)
    (change,) = load_goal_changes(data_path(*REAL, "Goals.txt"))
    assert (change.iteration, change.state, change.value) == (1601, 34, 1.0)


def test_map_data() -> None:
    centres = load_voronoi_centres(data_path(*REAL, "mapDataPath", "voronoiCenters_exp.dat"))
    assert centres.shape == (38, 2)
    np.testing.assert_allclose(centres[1], [0.713077, -0.0244587])
    assert load_cell_radius(data_path(*REAL, "mapDataPath", "param_exp0.txt")) == 0.35
    log = load_pose_log(data_path(*REAL, "mapDataPath", "poseCell_log20180615-112601.dat"))
    assert len(log) == 15424
    assert log.n_cells[-1] == 38 and np.all(np.diff(log.n_cells) >= 0)
    assert set(np.unique(log.cell)) == set(range(38))
    occupancy = load_ros_map(data_path(*REAL, "mapDataPath", "mymap.yaml"))
    assert occupancy.image.shape == (480, 640)
    assert occupancy.resolution == 0.05 and occupancy.origin == (-12.2, -12.2)
    # read the ROS way (first row on top), the trajectory crosses walls ...
    rows, cols = occupancy.world_to_pixel(log.xy).T
    assert np.mean(occupancy.image[rows, cols] > 250) < 0.8
    # ... read with the first row at the bottom, every pose and centre is on a free pixel
    flipped = load_ros_map(data_path(*REAL, "mapDataPath", "mymap.yaml"), first_row="bottom")
    np.testing.assert_array_equal(flipped.image, occupancy.image[::-1])
    for points in (log.xy, centres):
        rows, cols = flipped.world_to_pixel(points).T
        assert np.all(flipped.image[rows, cols] > 250)


# ------------------------------------------------------------------ malformed files
# (file name, content, loader, keyword arguments, line of the error, message pattern)
MALFORMED: list[tuple[str, str, Callable[..., object], dict[str, Any], int, str]] = [
    ("c.txt", "0,0,1, 2.0\n0,1,x, 1.0\n", load_transition_counts, {}, 2,
     "state s1 'x' is not a number"),
    ("neg.txt", "0,0,1, 2.0\n0,1,1, -1.0\n", load_transition_counts, {}, 2, "negative"),
    ("frac.txt", "0,0,1, 2.5\n", load_transition_counts, {}, 1, "whole number"),
    ("range.txt", "0,0,1, 2.0\n0,1,36, 1.0\n", load_transition_counts, {"n_states": 36}, 2,
     r"state s1 36 out of range \[0, 36\)"),
    ("act.txt", "0,8,1, 2.0\n", load_transition_counts, {}, 1, "action a 8 out of range"),
    ("t.txt", "0,0,0, 0.5\n0,0,1, 0.4\n1,0,1, 1.0\n", load_transition_table,
     {"n_states": 2}, 2, r"\(s0=0, a=0\) sum to 0.9"),
    ("t2.txt", "0,0,0, 1.5\n", load_transition_table, {"n_states": 2}, 1, r"not in \[0, 1\]"),
    ("s.csv", "x,y\n", load_state_coords, {}, 1, "header 'state,x,y'"),
    ("s2.csv", "state,x,y\n0,0.1,0.2\n0,0.3,0.4\n", load_state_coords, {}, 3,
     "already given at line 2"),
    ("s3.csv", "state,x,y\n0,0.1,0.2\n5,0.3,0.4\n", load_state_coords, {}, 3, "out of range"),
    ("v.dat", "0 0 0 0\n1 0.5\n", load_voronoi_centres, {}, 2, "expected 'id x y"),
    ("k.txt", "# c\ninit 0 32\ngoal 18\n", load_key_states, {}, 3,
     "expected 'goal STATE VALUE'"),
    ("k2.txt", "init 0 40\ngoal 18 1\n", load_key_states, {"n_states": 38}, 1, "out of range"),
    ("k3.txt", "init 0\ngoal 1 1\nteleport 3\n", load_key_states, {}, 3,
     "unknown keyword 'teleport'"),
    ("p.dat", "1.0 0 0 0 0 1\n2.0 0 0 0 0\n", load_pose_log, {}, 2, "expected 6 fields"),
    ("p2.dat", "1.0 0 0 0 0 2\n2.0 0 0 0 1 1\n", load_pose_log, {}, 2, "n_cells decreases"),
    ("p3.dat", "1.0 0 0 0 0 1\n2.0 0 0 0 3 2\n", load_pose_log, {}, 2, "cell id 3 >= 2 cells"),
    ("p4.dat", "1.0 0 nan 0 0 1\n", load_pose_log, {}, 1, "y 'nan' is not finite"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "text", "loader", "kwargs", "line", "message"),
    MALFORMED,
    ids=[case[0] for case in MALFORMED],
)
def test_malformed_file_error_names_file_and_line(
    tmp_path: Path,
    name: str,
    text: str,
    loader: Callable[..., object],
    kwargs: dict[str, Any],
    line: int,
    message: str,
) -> None:
    p = write(tmp_path, name, text)
    with raises_at(p, line, message):
        loader(p, **kwargs)


def test_counts_duplicate_lines(tmp_path: Path) -> None:
    # require_exits=False: these two-state files lead to state 1 and never leave it.
    p = write(tmp_path, "dup.txt", "0,0,1, 2.0\n\n0,0,1, 1.0\n")
    with raises_at(p, 3, "already listed at line 1"):
        load_transition_counts(p, require_exits=False)
    assert load_transition_counts(p, duplicates="sum", require_exits=False).counts[0, 0, 1] == 3


def test_counts_short_line_only_skipped_at_the_end(tmp_path: Path) -> None:
    p = write(tmp_path, "mid.txt", "0,0,1, 2.0\n31\n0,1,1, 1.0\n")
    with raises_at(p, 2, "expected 4 comma-separated fields"):
        load_transition_counts(p)
    assert load_transition_counts(p, short_lines="skip", require_exits=False).total == 3
    p = write(tmp_path, "end.txt", "0,0,1, 2.0\n0,1,1, 1.0\n31")
    counts = load_transition_counts(p, require_exits=False)
    assert counts.total == 3 and counts.skipped_lines == (3,)
    with raises_at(p, 3, "expected 4"):
        load_transition_counts(p, short_lines="error")
    # with the default check, state 1 (reached, never left) marks the file as cut short
    with raises_at(p, 3, re.escape("1 state(s) have no outgoing count: 1 (state 1 is reached")):
        load_transition_counts(p)


def test_realistic_world_errors(tmp_path: Path) -> None:
    p = write(tmp_path, "w.json", '{"transitionActions": [\n{"state": 0,\n "transitions": [}\n]}')
    with raises_at(p, 3, "invalid JSON"):
        load_realistic_world(p)
    bad = '{"transitionActions": [{"state": 0, "transitions": [{"action": 9, "state": 1, "prob": 2}]}]}'
    p = write(tmp_path, "w2.json", bad)
    with pytest.raises(RobotDataError, match=r"transitionActions\[0\]\.transitions\[0\].*action 9"):
        load_realistic_world(p)
    neg = '{"transitionActions": [{"state": 0, "transitions": [{"action": 1, "state": 1, "prob": -2}]}]}'
    p = write(tmp_path, "w3.json", neg)
    with pytest.raises(RobotDataError, match="negative"):
        load_realistic_world(p)
    dup = (
        '{"transitionActions": [{"state": 0, "transitions": [{"action": 1, "state": 1, "prob": 2},'
        ' {"action": 1, "state": 1, "prob": 3}]}]}'
    )
    p = write(tmp_path, "w4.json", dup)
    assert load_realistic_world(p).counts[0, 1, 1] == 5
    with pytest.raises(RobotDataError, match=r"transitions\[1\].*already listed"):
        load_realistic_world(p, duplicates="error")


def test_pgm_and_yaml(tmp_path: Path) -> None:
    image = np.array([[0, 128, 255], [10, 20, 30]], dtype=np.uint8)
    pgm = tmp_path / "m.pgm"
    pgm.write_bytes(b"P5\n# comment\n3 2\n255\n" + image.tobytes())
    np.testing.assert_array_equal(read_pgm(pgm), image)
    ascii_pgm = write(tmp_path, "a.pgm", "P2\n3 2\n255\n0 128 255\n10 20 30\n")
    np.testing.assert_array_equal(read_pgm(ascii_pgm), image)
    short = tmp_path / "s.pgm"
    short.write_bytes(b"P5\n3 2\n255\n" + image.tobytes()[:4])
    with pytest.raises(RobotDataError, match="4 pixels, header says 6"):
        read_pgm(short)
    yaml = write(tmp_path, "m.yaml", "image: m.pgm\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\n")
    occupancy = load_ros_map(yaml)
    assert occupancy.extent == (1.0, 2.5, 2.0, 3.0)
    # pixel (row 0, col 0) is the top-left, i.e. world (1.25, 2.75)
    np.testing.assert_array_equal(occupancy.world_to_pixel(np.array([[1.25, 2.75]])), [[0, 0]])
    assert occupancy.occupied[0, 0] and not occupancy.occupied[0, 2]
    yaml = write(tmp_path, "b.yaml", "image: m.pgm\nresolution: fine\norigin: [1.0, 2.0, 0.0]\n")
    with raises_at(yaml, 2, "resolution: 'fine' is not a number"):
        load_ros_map(yaml)
