"""Marker alias table, and the .trc/.mot writers read back by the package's own readers."""

from __future__ import annotations

import numpy as np
import pytest

from gaitmodels.errors import MissingDataError
from gaitmodels.io import DEFAULT_ALIASES, find_marker, get_marker, normalise, read_trial, write_mot, write_trc
from gaitmodels.markers import toe_markers
from gaitmodels.trial import ForcePlate, Markers


@pytest.mark.parametrize("name", ["R.ASIS", "RASI", "r.ASIS", "R_ASIS", "r asis", "RASIS"])
def test_asis_spellings_resolve(name):
    assert find_marker([name, "L.ASIS"], "RASI") == name
    assert find_marker([name, "L.ASIS"], "LASI") == "L.ASIS"


def test_table_entries_and_substitutes():
    assert normalise("R.Toe.Tip") == "rtoetip"
    assert find_marker(["V.Sacral"], "SACR") == "V.Sacral"
    assert find_marker(["L_calc"], "LHEE") == "L_calc"
    assert find_marker(["R.Toe.Tip", "R.MT2"], "RTOE") == "R.Toe.Tip"  # real toe preferred
    assert find_marker(["R.MT2"], "RTOE") == "R.MT2"  # documented substitute
    assert find_marker(["R.Knee.Medial", "R.Knee"], "RKNE") == "R.Knee"
    assert find_marker(["R.Ankle.Medial"], "RMED") == "R.Ankle.Medial"
    for c in ("RGTR", "LHJC", "RMT1", "LMT5", "RKNM", "LANK", "RPSI"):
        assert c in DEFAULT_ALIASES
    assert find_marker(["Hip_R_Front"], "RASI") is None
    # the distal end of a foot: the toe marker (or MT2), else both metatarsal heads, else nothing
    assert toe_markers(["R.MT1", "R.MT5", "R.MT2"], "R") == ("R.MT2",)
    assert toe_markers(["R.MT1", "R.MT5", "L.MT1"], "R") == ("R.MT1", "R.MT5")
    assert toe_markers(["R.MT1", "R.MT5", "L.MT1"], "L") == ()
    assert find_marker(["Hip_R_Front"], "RASI", aliases={"RASI": ["Hip_R_Front"]}) == "Hip_R_Front"


def _markers():
    t = np.arange(0, 2, 0.01)
    pos = {"R.ASIS": np.column_stack([1.2 * t, -0.12 + 0 * t, 0.95 + 0.02 * np.sin(4 * np.pi * t)]),
           "Dead": np.full((t.size, 3), np.nan)}  # fmt: skip
    return Markers(t, pos, 100.0)


def test_get_marker_errors_list_names_and_fix():
    m = _markers()
    assert get_marker(m, "RASI").shape == (200, 3)
    with pytest.raises(MissingDataError, match=r"walk\.trc: marker LASI not found.*L\.ASIS.*R\.ASIS.*aliases="):
        get_marker(m, "LASI", path="walk.trc")
    with pytest.raises(MissingDataError, match=r"Dead.*\(NaN\) in every frame"):
        get_marker(m, "Dead")


def test_trc_mot_round_trip(tmp_path):
    t = np.arange(0, 2, 0.01)
    markers = Markers(t, {
        "RASI": np.column_stack([1.2 * t, -0.12 + 0 * t, 0.95 + 0.02 * np.sin(4 * np.pi * t)]),
        "LASI": np.column_stack([1.2 * t, 0.12 + 0 * t, 0.95 + 0.02 * np.sin(4 * np.pi * t)]),
        "RHEE": np.column_stack([1.2 * t - 0.05, -0.1 + 0 * t, 0.05 + 0 * t]),
    }, 100.0)  # fmt: skip
    fz = np.clip(800 * np.sin(2 * np.pi * t), 0, None)
    fx = -100 * np.sin(4 * np.pi * t) * (fz > 0)
    plate = ForcePlate("p", t, np.column_stack([fx, 5 + 0 * t, fz]), np.column_stack([1.2 * t, -0.1 + 0 * t, 0 * t]),
                       100.0, free_moment=np.full(t.size, 0.5))  # fmt: skip
    write_trc(tmp_path / "synthetic.trc", markers)
    write_mot(tmp_path / "synthetic_grf.mot", [plate])
    back = read_trial(tmp_path / "synthetic.trc")
    assert back.notes["source_axes"] == "vertical +Y, forward +X" and back.treadmill is False
    for n in markers.names:
        np.testing.assert_allclose(back.markers.positions[n], markers.positions[n], atol=1e-6)
    got = back.plates[0]
    np.testing.assert_allclose(got.force, plate.force, atol=1e-5)
    np.testing.assert_allclose(got.free_moment, 0.5)
    loaded = fz >= 10
    np.testing.assert_allclose(got.cop[loaded], plate.cop[loaded], atol=1e-6)
    assert np.isnan(got.cop[~loaded]).all()
