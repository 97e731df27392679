"""Autonomous state decomposition, counting, the simulated robot and mdp_from_counts."""

from __future__ import annotations

import numpy as np
import pytest

from neurorl.data import data_path
from neurorl.robot import (
    CIRCULAR_CREATION_DISTANCE,
    DiffDriveConfig,
    DiffDriveRobot,
    counts_from_positions,
    counts_from_states,
    decompose,
    explore,
    load_pose_log,
    load_state_coords,
    mdp_from_counts,
    simulate_robot_data,
    voronoi_assign,
)


def pairwise(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)


def random_walk(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(scale=0.05, size=(n, 2)), axis=0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_decomposition_spacing_and_coverage(seed: int) -> None:
    radius = 0.15
    points = random_walk(3000, seed)
    dec = decompose(points, radius)
    distances = pairwise(dec.centres) + np.eye(dec.n_states) * 1e9
    assert distances.min() > radius  # no two centres within r
    # every visited point within r of a centre: of its online state and of the final diagram
    nearest = np.linalg.norm(points[:, None] - dec.centres[None], axis=-1).min(axis=1)
    assert nearest.max() <= radius
    online = np.linalg.norm(points - dec.centres[dec.labels], axis=1)
    assert online.max() <= radius
    # each centre is the point that created it, in order
    np.testing.assert_array_equal(dec.centres, points[dec.created_at])
    assert np.all(np.diff(dec.created_at) > 0)
    # the final partition is the Voronoi one
    np.testing.assert_array_equal(dec.assign(points), voronoi_assign(points, dec.centres))


def test_decomposition_hand_example() -> None:
    points = np.array([[0, 0], [0.1, 0], [0.25, 0], [0.2, 0.0], [0, 0.5], [0.26, 0]])
    dec = decompose(points, 0.2)
    np.testing.assert_allclose(dec.centres, [[0, 0], [0.25, 0], [0, 0.5]])
    assert dec.labels.tolist() == [0, 0, 1, 1, 2, 1]
    assert dec.created_at.tolist() == [0, 2, 4]
    # extending an existing map keeps its ids
    more = decompose(np.array([[0.01, 0.0], [1.0, 1.0]]), 0.2, initial_centres=dec.centres)
    assert more.n_states == 4 and more.labels.tolist() == [0, 3]
    assert more.created_at.tolist() == [-1, -1, -1, 1]
    with pytest.raises(ValueError, match="radius must be positive"):
        decompose(points, 0.0)
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        decompose(np.zeros((3, 3)), 0.1)


def test_shipped_centres_are_two_radii_apart() -> None:
    # why CIRCULAR_CREATION_DISTANCE is 2 x 15 cm
    coords = load_state_coords(data_path("Massi2022", "state_coords_derived.csv"))
    nearest = (pairwise(coords) + np.eye(36) * 9).min(axis=1)
    assert nearest.min() == pytest.approx(CIRCULAR_CREATION_DISTANCE, abs=0.005)


def test_decompose_pose_log() -> None:
    log = load_pose_log(
        data_path("combining_MB_MF_replay", "mapDataPath", "poseCell_log20180615-112601.dat")
    )
    dec = decompose(log.xy, 0.7)
    assert dec.centres.shape[1] == 2 and 20 < dec.n_states < 60
    assert (pairwise(dec.centres) + np.eye(dec.n_states) * 9).min() > 0.7


def test_counts_from_states() -> None:
    counts = counts_from_states([0, 1, 0, 0], [2, 0, 2, 1], [1, 1, 1, 0], 2, 3)
    assert counts[0, 2, 1] == 2 and counts[1, 0, 1] == 1 and counts[0, 1, 0] == 1
    assert counts.sum() == 4
    with pytest.raises(ValueError, match="action 3 at step 0 out of range"):
        counts_from_states([0], [3], [1], 2, 3)
    centres = np.array([[0.0, 0.0], [1.0, 0.0]])
    c = counts_from_positions([[0.1, 0], [0.9, 0]], [4, 0], [[0.8, 0], [0.2, 0.1]], centres)
    assert c[0, 4, 1] == 1 and c[1, 0, 0] == 1


def test_robot_moves_in_the_commanded_direction_and_stays_inside() -> None:
    quiet = DiffDriveConfig(heading_noise=0.0, wheel_noise=0.0, slip_noise=0.0)
    robot = DiffDriveRobot(quiet)
    rng = np.random.default_rng(0)
    robot.act(2, rng)  # heading pi/2: +y
    np.testing.assert_allclose(robot.position, [0.0, quiet.step_length], atol=1e-12)
    for _ in range(10):  # drive into the wall: stops inside
        _, stopped = robot.act(2, rng)
    assert stopped and np.linalg.norm(robot.position) <= quiet.free_radius
    run = explore(500, np.random.default_rng(1))
    assert np.all(np.linalg.norm(run.path, axis=1) <= DiffDriveConfig().free_radius + 1e-12)
    np.testing.assert_array_equal(run.starts[1:], run.ends[:-1])
    # noisy displacement: mean direction of action 0 is +x within a few degrees
    moved = (run.ends - run.starts)[(run.actions == 0) & ~run.stopped]
    angle = np.degrees(np.arctan2(moved[:, 1].mean(), moved[:, 0].mean()))
    assert abs(angle) < 5
    with pytest.raises(ValueError, match="step_length must be positive"):
        DiffDriveConfig(step_length=0)


def test_simulate_robot_data_and_mdp() -> None:
    data = simulate_robot_data(3, n_mapping_actions=1500, n_counting_actions=5357)
    assert data.counts.sum() == 5357
    dec = data.decomposition
    assert (pairwise(dec.centres) + np.eye(dec.n_states) * 9).min() > 0.30
    assert 25 < dec.n_states < 70
    mdp = mdp_from_counts(data.counts, no_data="stay", state_coords=dec.centres, goal=0)
    sums = mdp.transition.sum(axis=-1)
    np.testing.assert_allclose(sums[mdp.allowed_actions], 1.0)
    det = mdp_from_counts(data.counts, world="deterministic", no_data="stay")
    assert np.all(det.entropy == 0)
    assert np.all(
        det.transition.argmax(-1)[det.allowed_actions]
        == mdp.transition.argmax(-1)[det.allowed_actions]
    )
    assert mdp.entropy.max() > 0  # the simulated world is stochastic
    # same seed, same data; another seed differs
    again = simulate_robot_data(3, n_mapping_actions=1500, n_counting_actions=5357)
    np.testing.assert_array_equal(again.counts, data.counts)
    other = simulate_robot_data(4, n_mapping_actions=1500, n_counting_actions=100)
    assert other.counts.sum() == 100 and not np.array_equal(
        other.mapping.path[:50], data.mapping.path[:50]
    )


def test_mdp_from_counts_rejects_states_without_data() -> None:
    counts = np.zeros((2, 1, 2))
    counts[0, 0, 1] = 3
    with pytest.raises(ValueError, match=r"states \[1\] have no counted action"):
        mdp_from_counts(counts)
    mdp = mdp_from_counts(counts, no_data="stay")
    assert mdp.transition[1, 0, 1] == 1
