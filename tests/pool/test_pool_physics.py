import math

import numpy as np
import pytest

from neurorl.pool.events import simulate
from neurorl.pool.shots import execute_action, shoot, strike
from neurorl.pool.table import BallPhysics, Layout, Table

PHYS = BallPhysics()
MU_G = PHYS.mu_slide * PHYS.gravity


def test_energy_never_increases_on_random_shots():
    rng = np.random.default_rng(0)
    layout = Layout()
    for _ in range(60):
        angle = layout.ghost_ball_angle() + rng.uniform(-40, 40)
        outcome = shoot(
            layout, angle, rng.uniform(0.3, 4.0), follow=rng.uniform(-0.6, 0.6), t_min=3.0
        )
        energies = np.array(outcome.result.energies)
        assert np.all(np.diff(energies) <= 1e-12 * energies[0])
        assert energies[-1] < energies[0]


def test_sliding_then_rolling_matches_closed_form():
    v0 = 2.0
    result = simulate(np.array([[0.2, -0.8]]), np.array([[0.0, v0]]), table=Table(), t_max=0.5)
    slide, roll = result.segments[0][:2]
    assert slide.duration == pytest.approx(2 * v0 / (7 * MU_G))
    assert roll.v0[1] == pytest.approx(5 / 7 * v0)
    # distance while sliding: v0 t - mu g t^2 / 2 = 12 v0^2 / (49 mu g)
    assert roll.r0[1] - slide.r0[1] == pytest.approx(12 * v0**2 / (49 * MU_G))


def test_rolling_ball_stops_after_v2_over_2_mu_g():
    v = 0.5
    result = simulate(
        np.array([[0.2, -1.0]]), np.array([[0.0, v]]), np.array([[0.0, v]]), t_max=20.0
    )
    final = result.positions(0, np.array([100.0]))[0]
    assert final[1] - (-1.0) == pytest.approx(v**2 / (2 * PHYS.mu_roll * PHYS.gravity))


def _rail_bounce(physics):
    table = Table()
    # rolling towards the x_min rail at 45 degrees, well away from any pocket
    result = simulate(
        np.array([[0.2, 0.0]]),
        np.array([[-0.6, 0.6]]),
        np.array([[-0.6, 0.6]]),
        table=table,
        physics=physics,
        t_max=1.0,
    )
    cushion = [e for e in result.events if e[1] == "cushion"]
    assert len(cushion) == 1
    t_hit = cushion[0][0]
    assert result.positions(0, np.array([t_hit]))[0][0] == pytest.approx(table.x_min + PHYS.radius)
    before = result.velocities(0, np.array([t_hit - 1e-9]))[0]
    after = result.velocities(0, np.array([t_hit + 1e-9]))[0]
    return before, after, result


def test_frictionless_cushion_restitution_along_the_raised_contact():
    """Han's contact sits above the centre: without friction the horizontal normal speed becomes
    -v_n ((1 + e) cos^2 theta - 1), sin theta = h / R - 1, and the tangential speed is kept."""
    physics = BallPhysics(mu_cushion=0.0)
    before, after, _ = _rail_bounce(physics)
    sin_t = physics.cushion_height / physics.radius - 1.0
    factor = (1 + physics.e_cushion) * (1 - sin_t**2) - 1
    assert after[0] == pytest.approx(-factor * before[0], rel=1e-6)
    assert after[1] == pytest.approx(before[1], rel=1e-6)


def test_cushion_friction_slows_the_tangential_speed_and_loses_energy():
    before, after, result = _rail_bounce(BallPhysics())
    assert after[0] > 0 and 0 < after[1] < before[1]
    energies = np.array(result.energies)
    assert np.all(np.diff(energies) <= 1e-12)


@pytest.mark.parametrize("e_ball", [1.0, 0.95])
def test_collision_angles_follow_equal_mass_rule(e_ball):
    physics = BallPhysics(e_ball=e_ball, ball_friction=(0.0, 0.0, 0.0))
    r = physics.radius
    cut = math.radians(30.0)
    # cue ball moving +z; target offset so that the line of centres is 30 degrees off the path
    target = np.array([0.2 + 2 * r * math.sin(cut), 0.0])
    cue = np.array([0.2, -0.3])
    result = simulate(
        np.array([cue, target]),
        np.array([[0.0, 1.5], [0.0, 0.0]]),
        table=Table(),
        physics=physics,
        t_max=0.3,
    )
    t_col = next(e[0] for e in result.events if e[1] == "ball_ball")
    v_in = result.velocities(0, np.array([t_col - 1e-9]))[0]
    v_cue = result.velocities(0, np.array([t_col + 1e-9]))[0]
    v_obj = result.velocities(1, np.array([t_col + 1e-9]))[0]
    p_cue, p_obj = (
        result.positions(0, np.array([t_col]))[0],
        result.positions(1, np.array([t_col]))[0],
    )
    normal = (p_obj - p_cue) / np.linalg.norm(p_obj - p_cue)
    # the object ball leaves along the line of centres with (1+e)/2 of the normal speed
    assert v_obj[0] * normal[1] - v_obj[1] * normal[0] == pytest.approx(0.0, abs=1e-9)
    assert v_obj @ normal == pytest.approx(0.5 * (1 + e_ball) * (v_in @ normal))
    # the cue ball keeps its tangential speed; with e = 1 the two leave at 90 degrees
    cos_angle = v_cue @ v_obj / (np.linalg.norm(v_cue) * np.linalg.norm(v_obj))
    expected_cue = v_in - 0.5 * (1 + e_ball) * (v_in @ normal) * normal
    np.testing.assert_allclose(v_cue, expected_cue, atol=1e-9)
    if e_ball == 1.0:
        assert cos_angle == pytest.approx(0.0, abs=1e-6)
    assert abs(math.degrees(math.acos(normal @ np.array([0.0, 1.0]))) - 30.0) < 1e-6


def test_throw_keeps_the_equal_mass_rule_within_tolerance():
    """With ball friction (default) the object ball is thrown by < 3 degrees off the line of
    centres, and the balls separate at 90 +- 5 degrees for cuts of 30-60 degrees (e_b = 0.95)."""
    physics = BallPhysics()
    r = physics.radius
    for cut_deg in (30.0, 45.0, 60.0):
        cut = math.radians(cut_deg)
        target = np.array([0.2 + 2 * r * math.sin(cut), 0.0])
        result = simulate(
            np.array([[0.2, -0.3], target]),
            np.array([[0.0, 1.5], [0.0, 0.0]]),
            physics=physics,
            t_max=0.3,
        )
        t_col = next(e[0] for e in result.events if e[1] == "ball_ball")
        v_cue = result.velocities(0, np.array([t_col + 1e-9]))[0]
        v_obj = result.velocities(1, np.array([t_col + 1e-9]))[0]
        line = target - result.positions(0, np.array([t_col]))[0]
        throw = math.degrees(
            math.acos(v_obj @ line / (np.linalg.norm(v_obj) * np.linalg.norm(line)))
        )
        separation = math.degrees(
            math.acos(v_cue @ v_obj / (np.linalg.norm(v_cue) * np.linalg.norm(v_obj)))
        )
        assert 0.0 < throw < 3.0
        assert abs(separation - 90.0) < 5.0


def _straight_layout(distance_to_pocket=0.3, cue_behind=0.5):
    table = Table()
    corner = np.array([table.x_min, table.z_max])
    inward = np.array([1.0, -1.0]) / math.sqrt(2)
    target = corner + inward * distance_to_pocket
    cue = target + inward * cue_behind
    layout = Layout(cue_ball=tuple(cue), target_ball=tuple(target), pocket=0, table=table)
    angle = math.degrees(math.atan2(-inward[1], -inward[0]))
    return layout, angle


def test_straight_shot_is_pocketed_and_ten_degrees_off_is_not():
    layout, angle = _straight_layout()
    assert layout.ghost_ball_angle() == pytest.approx(angle)
    assert execute_action(layout, angle, 1.5)
    for offset in (-10.0, 10.0):
        assert not execute_action(layout, angle + offset, 1.5)


def test_ghost_ball_aim_pockets_the_report_layout_and_rotation_breaks_it():
    layout = Layout()
    aim = layout.ghost_ball_angle()
    assert 104.1 < aim < 105.96  # inside the report's success range
    assert shoot(layout, aim, 1.5).pocketed
    assert not shoot(layout, aim, 1.5, rotation_deg=5.0).pocketed
    assert shoot(layout, aim - 5.0, 1.5, rotation_deg=5.0).pocketed
    assert not shoot(layout, aim, 0.15).pocketed  # too slow to reach the pocket


def test_strike_speed_and_natural_roll():
    v, q = strike(2.0, 90.0, PHYS)
    assert np.linalg.norm(v) == pytest.approx(4.0 / (1 + PHYS.mass / PHYS.cue_mass))
    assert np.linalg.norm(q) == 0.0
    v, q = strike(2.0, 0.0, PHYS, follow=0.4)  # natural roll height: q = v
    np.testing.assert_allclose(q, v)


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match="e_ball"):
        BallPhysics(e_ball=1.5)
    with pytest.raises(ValueError, match="ball_friction"):
        BallPhysics(ball_friction=(-0.1, 0.0, 0.0))
    with pytest.raises(ValueError, match="not on the table"):
        Layout(cue_ball=(5.0, 0.0))
    with pytest.raises(ValueError, match="positions and velocities"):
        simulate(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="follow"):
        strike(1.0, 0.0, PHYS, follow=1.2)
