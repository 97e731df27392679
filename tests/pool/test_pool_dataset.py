import numpy as np
import pytest

from neurorl.pool.dataset import (
    COLUMNS,
    RecordingError,
    load_recordings,
    write_recordings,
)


@pytest.fixture
def frame(small_study):
    return small_study[0].copy()


def _load(frame, tmp_path, strict=True):
    path = write_recordings(frame, tmp_path / "recordings.parquet", {"sample_rate_hz": 90.0})
    return load_recordings(path, strict=strict)


def _rows(frame, participant, trial):
    return np.flatnonzero((frame["participant"] == participant) & (frame["trial"] == trial))


def test_simulated_recording_round_trips_clean(frame, tmp_path):
    loaded = _load(frame, tmp_path)
    assert loaded.problems == ()
    assert loaded.sample_rate == 90.0
    assert loaded.metadata["schema_version"] == 1
    assert list(loaded.frame.columns) == list(COLUMNS)
    assert len(loaded.frame) == len(frame)
    np.testing.assert_array_equal(loaded.frame["cueposfront_x"], frame["cueposfront_x"])
    # physically sensible: balls at table height, |cuedir| = cue length, 20 shots
    assert np.isin(
        loaded.frame["cueballpos_y"].astype(float).round(3), [0.85, 0.75]
    ).all()  # 0.75: pocketed
    norm = np.linalg.norm(loaded.frame[["cuedir_x", "cuedir_y", "cuedir_z"]].to_numpy(), axis=1)
    assert np.allclose(norm, 1.2, atol=5e-3)  # tracker noise 0.5 mm per marker
    assert loaded.frame.groupby(["participant", "trial"]).ngroups == 20


def test_missing_columns_are_named(frame, tmp_path):
    path = tmp_path / "bad.parquet"
    frame.drop(columns=["cuedir_z", "time"]).to_parquet(path)
    with pytest.raises(RecordingError, match=r"missing columns \['time', 'cuedir_z'\]"):
        load_recordings(path)


def test_not_a_parquet_file(tmp_path):
    path = tmp_path / "recordings.parquet"
    path.write_text("cueballpos_x,cueballpos_y\n1,2\n")
    with pytest.raises(RecordingError, match="not a readable Parquet file"):
        load_recordings(tmp_path)
    with pytest.raises(RecordingError, match="no such recording file"):
        load_recordings(tmp_path / "absent.parquet")


def test_problems_are_reported_by_trial(frame, tmp_path):
    rows = _rows(frame, 0, 2)
    time = frame["time"].to_numpy().copy()
    time[rows[10]] = time[rows[8]]  # non-monotonic
    frame["time"] = time
    frame = frame.drop(index=_rows(frame, 1, 3)[20:25]).reset_index(drop=True)  # a gap
    nan_rows = _rows(frame, 0, 4)[30:34]
    frame.loc[nan_rows, "cueposback_x"] = np.nan  # a NaN run of 4
    frame.loc[_rows(frame, 1, 5)[3], "targetballpos_z"] = 55.0  # impossible
    frame.loc[_rows(frame, 0, 6)[7], "success"] = not frame.loc[_rows(frame, 0, 6)[0], "success"]
    with pytest.raises(RecordingError) as info:
        _load(frame, tmp_path)
    message = str(info.value)
    assert "participant 0 trial 2: non-monotonic-time" in message
    assert "participant 1 trial 3: gap" in message
    assert "participant 0 trial 4: nan-run: column 'cueposback_x'" in message
    assert "(30, 4)" in message
    assert "participant 1 trial 5: impossible-value: column 'targetballpos_z' = 55" in message
    assert (
        "participant 0 trial 6: inconsistent-label: column 'success' changes within the trial (from False to True)"
        in message
    )
    report = _load(frame, tmp_path, strict=False)
    kinds = sorted({p.kind for p in report.problems})
    assert kinds == [
        "gap",
        "impossible-value",
        "inconsistent-label",
        "nan-run",
        "non-monotonic-time",
    ]
    # the repeated time stamp is also followed by a two-sample gap
    assert [p.kind for p in report.problems if p.trial == 2] == ["non-monotonic-time", "gap"]
    assert len(report.problems) == 6


def test_unsupported_schema_version(frame, tmp_path):
    path = write_recordings(frame, tmp_path / "r.parquet", {"schema_version": 99})
    with pytest.raises(RecordingError, match="schema_version 99"):
        load_recordings(path)
