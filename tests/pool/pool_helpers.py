"""Hand-made pool recordings shared by the tests."""

import math

import numpy as np
import pandas as pd

from neurorl.pool.dataset import TRACKED_COLUMNS

RATE = 90.0
RADIUS = 0.028575


def synthetic_trial(hit, theta_deg, accel, n=60, elevation_deg=5.0, contact_frac=0.5):
    """A hand-made shot: the cue tip accelerates uniformly along a fixed direction and the ball
    leaves at 2 m/s; the contact falls ``contact_frac`` of a sample before sample ``hit``."""
    th, el = math.radians(theta_deg), math.radians(elevation_deg)
    unit = np.array([math.cos(el) * math.cos(th), -math.sin(el), math.cos(el) * math.sin(th)])
    ball0 = np.array([0.04, 0.85, -0.32])
    tau = (np.arange(n) - hit + contact_frac) / RATE
    speed_at_contact = 1.2
    s = speed_at_contact * tau + 0.5 * accel * tau**2
    front = ball0 - RADIUS * unit + s[:, None] * unit
    ball = np.where(
        (tau > 0)[:, None], ball0 + 2.0 * np.clip(tau, 0, None)[:, None] * unit * [1, 0, 1], ball0
    )
    vel = np.where((tau > 0)[:, None], 2.0 * unit * [1, 0, 1], 0.0)
    back = front - 1.2 * unit
    target = np.tile([-0.21, 0.85, 0.54], (n, 1))
    corner = np.tile([-0.31, 0.83, 0.65], (n, 1))
    return np.concatenate([ball, vel, target, corner, front, back, front - back], axis=1)


def synthetic_frame(specs, participant=0, n=60):
    """Recording table of synthetic trials, specs = [(hit, theta, accel, success), ...]."""
    parts = []
    for trial, (hit, theta, accel, success) in enumerate(specs, start=1):
        values = synthetic_trial(hit, theta, accel, n=n)
        n = len(values)
        frame = pd.DataFrame(values.astype(np.float32), columns=list(TRACKED_COLUMNS))
        frame.insert(0, "participant", participant)
        frame.insert(1, "group", "reward")
        frame.insert(2, "block", 1 + (trial - 1) // 5)
        frame.insert(3, "trial", trial)
        frame.insert(4, "sample", np.arange(n))
        frame.insert(5, "time", np.arange(n) / RATE)
        frame["success"] = success
        frame["rotation_deg"] = np.float32(0.0)
        parts.append(frame)
    return pd.concat(parts, ignore_index=True)
