"""Gait type (issue 22 item 4), on files built by the tests from the shared recordings: running (flight phases spliced
into real walking, sped up) is recognised and refused by every walking model with that word and the evidence; real
walking is not; closing steps at the edge of the capture volume are flagged and kept out of the roll factor's
medians, style shares and measured cadence and speed."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_data

import gaitmodels as gm
from gaitmodels.cli import main
from gaitmodels.errors import RunningError
from gaitmodels.gait.cycles import detect_gait_events
from gaitmodels.io.mot import write_mot
from gaitmodels.io.trc import write_trc
from gaitmodels.trial import ForcePlate, Markers, Trial

BMC_MASS_KG = 72.5  # the bmc_walk subject's mass estimated from its force (test_gait_real)
CAMARGO_MASS_KG = 74.8
FOOT_MARKERS = ("Heel", "MT1", "MT2", "MT5", "Ankle", "Ankle.Medial")  # bmc_walk's foot markers (R./L. prefix)


def _shrunk_time(time: np.ndarray, touchdowns: np.ndarray, liftoffs: np.ndarray, cut_s: float) -> np.ndarray:
    """Per sample of ``time``, the original time to read the signal at so that each stance [td, lo] becomes
    [td + cut, lo − cut] (its middle kept, the swing around it longer): a flight phase spliced in where walking has
    double support. Stance ends outside the record (NaN) stay where they are."""
    orig = [time[0], time[-1]]
    new = [time[0], time[-1]]
    for td, lo in zip(touchdowns, liftoffs):
        for t, shift in ((td, cut_s), (lo, -cut_s)):
            if np.isfinite(t) and time[0] < t + shift < time[-1]:
                orig.append(t), new.append(t + shift)
    order = np.argsort(new)
    assert np.all(np.diff(np.asarray(orig)[order]) > 0), "stance cut too long for this recording"
    return np.interp(time, np.asarray(new)[order], np.asarray(orig)[order])


def _resample(time: np.ndarray, at: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` (n,) or (n, k) sampled at ``time``, read at the times ``at`` (linear; NaN stays NaN nearby)."""
    v = values.reshape(len(time), -1)
    out = np.column_stack([np.interp(at, time, c) for c in v.T])
    return out.reshape(values.shape)


def running_from(trial: Trial, directory: Path, name: str, *, cut_s: float, speed_up: float,
                 markers: bool = True, forces: bool = True) -> tuple[Path, Path | None]:
    """A running-like trial from a real walking one: every stance of every plate and every foot's markers is cut by
    ``cut_s`` at both ends (the stance resampled onto its shorter middle, so both feet are unloaded and in the air
    where walking had double support), then the whole trial is played ``speed_up`` times faster (time divided,
    rates multiplied). Written as OpenSim .trc (lab frame) + .mot; returns the paths (markers path None without
    markers)."""
    ev = detect_gait_events(trial, require_cycle=False)
    plates = []
    if forces:
        for p in trial.plates:
            st = ev.plate_stances.get(p.name)
            at = p.time if st is None else _shrunk_time(p.time, st.touchdown_s, st.liftoff_s, cut_s)
            cop = np.where(np.isfinite(p.cop), p.cop, 0.0)
            loaded = _resample(p.time, at, np.isfinite(p.cop[:, 0]).astype(float)) > 0.999
            moment = None if p.free_moment is None else _resample(p.time, at, p.free_moment)
            plates.append(ForcePlate(p.name, p.time / speed_up, _resample(p.time, at, p.force),
                                     np.where(loaded[:, None], _resample(p.time, at, cop), np.nan),
                                     p.rate_hz * speed_up, moment, p.foot))
    trc = None
    if markers:
        m = trial.markers
        pos = dict(m.positions)
        for foot, prefix in (("right", "R."), ("left", "L.")):
            kin = [f for f in ev.kinematic_footfalls if f.foot == foot]
            at = _shrunk_time(m.time, np.array([f.touchdown_s for f in kin]), np.array([f.liftoff_s for f in kin]),
                              cut_s)
            for k in FOOT_MARKERS:
                if prefix + k in pos:
                    pos[prefix + k] = _resample(m.time, at, m.positions[prefix + k])
        trc = write_trc(directory / f"{name}.trc", Markers(m.time / speed_up, pos, m.rate_hz * speed_up))
    mot = write_mot(directory / f"{name}_grf.mot", plates) if plates else None
    return trc, mot


def _bmc(name: str = "walk1.trc") -> Trial:
    return gm.read_trial(shared_data("bmc_walk", name), mass_kg=BMC_MASS_KG)


@pytest.fixture(scope="module")
def sprint(tmp_path_factory) -> tuple[Path, Path]:
    """bmc_walk/walk1 (markers + 7 plates) with 0.15 s cut from both ends of every stance, played 2.5× faster."""
    return running_from(_bmc(), tmp_path_factory.mktemp("sprint"), "sprint", cut_s=0.15, speed_up=2.5)


@pytest.fixture(scope="module")
def treadmill_run(tmp_path_factory) -> Path:
    """camargo_treadmill 40–60 s (stride ~1.0 s, forces only) with 0.13 s cut from both ends of every stance,
    played 2× faster."""
    trial = gm.read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), mass_kg=CAMARGO_MASS_KG,
                          leg_length_m=0.95).cropped(40.0, 60.0)
    return running_from(trial, tmp_path_factory.mktemp("treadmill_run"), "treadmill_run", cut_s=0.13, speed_up=2.0,
                        markers=False)[1]


def with_closing_step(directory: Path, step_m: float) -> tuple[Path, float]:
    """bmc_walk/walk1's markers with its last step made a closing step of ``step_m``: the striking foot's markers
    are moved back along the walking direction (+x), ramped over its last swing (from 0 at its liftoff to the full
    shift at its heel strike, held after), so it lands ``step_m`` ahead of the other heel. Written as .trc; returns
    the path and the closing step's heel-strike time [s]."""
    trial = replace(_bmc(), plates=())
    m = trial.markers
    kin = detect_gait_events(trial, require_cycle=False).kinematic_footfalls
    last = max((f for f in kin if np.isfinite(f.touchdown_s)), key=lambda f: f.touchdown_s)
    prefix = "R." if last.foot == "right" else "L."
    other = "L." if last.foot == "right" else "R."
    lift = max(f.liftoff_s for f in kin if f.foot == last.foot and f.liftoff_s < last.touchdown_s)
    prev = max(f.touchdown_s for f in kin if f.foot != last.foot and f.touchdown_s < last.touchdown_s)
    x = lambda name, t: float(np.interp(t, m.time, m.positions[name][:, 0]))  # noqa: E731
    shift = x(prefix + "Heel", last.touchdown_s) - x(other + "Heel", prev) - step_m
    ramp = np.clip((m.time - lift) / (last.touchdown_s - lift), 0.0, 1.0)
    pos = dict(m.positions)
    for k in FOOT_MARKERS:
        if prefix + k in pos:
            pos[prefix + k] = m.positions[prefix + k] - np.outer(shift * ramp, [1.0, 0.0, 0.0])
    return write_trc(directory / f"closing_{round(1000 * step_m)}mm.trc", Markers(m.time, pos, m.rate_hz)), \
        last.touchdown_s


# --- running ------------------------------------------------------------------------------------------------------

#: (folder, file, mass) of the shared walking recordings; every one is walking, from force and from markers
WALKS = (("camargo_treadmill", "treadmill_01_01_grf.mot", 74.8), ("opensim_gait2354", "subject01_walk1.trc", 72.6),
         ("bmc_walk", "walk1.trc", BMC_MASS_KG), ("bmc_walk", "walk2.trc", BMC_MASS_KG),
         ("addbio_subject4", "walking1.trc", 62.6), ("addbio_subject4", "walking2.trc", 62.6),
         ("addbio_subject4", "walking4.trc", 62.6), ("c3d_gait", "Gait.c3d", 70.0))


@pytest.mark.parametrize("folder,name,mass", WALKS, ids=[f"{w[0]}/{w[1]}" for w in WALKS])
def test_real_walking_is_walking_with_double_support_in_every_step(folder, name, mass):
    trial = gm.read_trial(shared_data(folder, name), mass_kg=mass)
    variants = [trial] + ([replace(trial, plates=())] if trial.markers is not None and trial.plates else [])
    for t in variants:
        gait = detect_gait_events(t, require_cycle=False).gait
        assert gait.kind == "walking" and gait.n_flight == 0 and gait.n_transitions >= 2
        assert gait.median_gap_s < -0.06  # ≥ 60 ms of double support (the shortest seen: 69 ms, c3d_gait markers)
        assert 90 < gait.cadence_steps_per_min < 130
        assert "no flight phase" in gait.evidence()


def test_sprint_is_running_from_force_and_from_markers(sprint):
    trc, mot = sprint
    both = gm.read_trial(trc, forces=mot, mass_kg=BMC_MASS_KG)
    expected = {"force plates and markers": both, "markers": replace(both, plates=()),
                "force plates": replace(both, markers=None)}
    for source, trial in expected.items():
        with pytest.raises(RunningError) as info:
            detect_gait_events(trial, require_cycle=False)
        gait, msg = info.value.gait, str(info.value)
        assert gait.kind == "running" and gait.source == source
        assert gait.n_flight == gait.n_transitions >= 3  # a flight between every two stances
        # walk1 is 109 steps/min at 1.19 m/s, played 2.5× faster; 0.3 s of stance cut per step minus ~0.1 s of
        # double support is 0.2 s of flight, 0.08 s after the speed-up (the kinematic events a little less)
        assert gait.cadence_steps_per_min == pytest.approx(2.5 * 109, abs=4)
        assert gait.median_gap_s == pytest.approx(0.08, abs=0.03)
        assert "running" in msg and f"flight phases in {gait.n_flight} of {gait.n_flight} steps" in msg
        assert f"{gait.cadence_steps_per_min:.0f} steps/min" in msg
        if trial.markers is not None:  # the speed of the straight pass
            assert gait.speed_m_s == pytest.approx(2.5 * 1.185, abs=0.03) and f"{gait.speed_m_s:.2f} m/s" in msg


def _run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_every_walking_command_refuses_the_sprint_and_says_running(sprint, tmp_path, capsys):
    trc, mot = sprint
    pair = [str(trc), "--forces", str(mot)]
    for args in (["cycles", *pair, "--mass", "72.5"], ["fit", *pair, "--mass", "72.5"],
                 ["stiffness", *pair, "--mass", "72.5"], ["stiffness", *pair],
                 ["rollfactor", *pair, "--mass", "72.5", "--json"], ["rollfactor", *pair, "--json"],
                 ["rollfactor", str(trc), "--json"], ["analyse", *pair, "--mass", "72.5", "--out", str(tmp_path)]):
        code, out, err = _run(capsys, *args)
        assert code != 0 and out == "", args  # no walking-model number with exit 0
        assert "this is running, not walking" in err and "flight phases in" in err and "steps/min" in err, args
    assert not (tmp_path / "summary.json").exists()
    code, out, _ = _run(capsys, "inspect", *pair, "--json")
    info = json.loads(out)
    assert code == 0 and info["gait"]["kind"] == "running" and info["gait"]["steps_with_flight"] == 4
    assert "running" in info["events"]["error"]
    code, out, _ = _run(capsys, "inspect", *pair)  # without a mass: said as running, not as an unknown mass
    assert code == 0 and "running: flight phases in 4 of 4 steps" in " ".join(out.split())


def test_treadmill_running_from_forces_is_unprocessable_in_a_study(treadmill_run, tmp_path):
    from gaitmodels.study import StudyStore, load_definition, run_study

    trial = gm.read_trial(treadmill_run, mass_kg=CAMARGO_MASS_KG)
    with pytest.raises(RunningError, match="this is running") as info:
        gm.average_cycle(trial)
    gait = info.value.gait
    # camargo 40–60 s: 118 steps/min with 0.125 s double support; 0.26 s cut per step, played 2× faster
    assert gait.n_flight == gait.n_transitions == 38 and gait.source == "force plates"
    assert gait.cadence_steps_per_min == pytest.approx(2 * 118, abs=2)
    assert gait.median_gap_s == pytest.approx((0.26 - 0.125) / 2, abs=0.01)
    manifest = tmp_path / "m.csv"
    manifest.write_text(f"trial,subject,mass_kg,leg_m\n{treadmill_run},S1,{CAMARGO_MASS_KG},0.95\n")
    db = tmp_path / "s.sqlite"
    analyses = ("cycles", "stiffness", "fit-bslip-c")
    summary = run_study(load_definition(manifest, analyses=analyses), db, workers=0)
    assert summary.counts["unprocessable"] == len(analyses) and summary.counts["done"] == 0
    with StudyStore(db) as s:
        reasons = s.metrics_frame().reason.tolist()
    assert all("this is running" in r and "flight phases in 38 of 38 steps" in r for r in reasons)


def test_a_walk_with_a_few_flight_steps_stays_walking():
    """Flight in one step of many (a hop, a stumble, an event error) does not make a walk a run."""
    from gaitmodels.gait.cycles import Footfall
    from gaitmodels.gait.gait_type import classify_gait

    ev = detect_gait_events(gm.read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"),
                                          mass_kg=CAMARGO_MASS_KG).cropped(40.0, 60.0))
    falls = list(ev.footfalls)
    falls[5] = Footfall(falls[5].foot, falls[5].touchdown_s + 0.2, falls[5].liftoff_s, falls[5].source)
    gait = classify_gait(falls)
    assert gait.kind == "walking" and gait.n_flight == 1 and gait.n_transitions == 38
    assert "flight phases in 1 of 38 steps" in gait.evidence()


# --- end steps ----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("step_m", [0.17, 0.006])
def test_a_closing_step_is_flagged_and_kept_out_of_the_roll_factor(step_m, tmp_path, capsys):
    path, strike_s = with_closing_step(tmp_path, step_m)
    code, out, _ = _run(capsys, "rollfactor", str(path), "--json")
    doc = json.loads(out)
    assert code == 0 and doc["n_steps"] == 3  # still listed, step by step
    end = doc["end_steps"]
    assert end["count"] == 1 and end["strike_time_s"] == [pytest.approx(strike_s, abs=0.01)]
    assert end["step_length_m"] == [pytest.approx(step_m, abs=0.003)] and doc["steps"]["end_step"] == [0, 0, 1]
    # the other two steps are walk1's first two: 0.633 + 0.693 m in 0.563 + 0.545 s
    assert doc["style_shares"]["inverted_pendulum"] == 1.0
    assert doc["measured"]["speed_m_s"] == pytest.approx((0.633 + 0.693) / (0.563 + 0.545), abs=0.002)
    assert doc["measured"]["cadence_steps_per_min"] == pytest.approx(120 / (0.563 + 0.545), abs=0.2)
    assert doc["measured"]["step_length_m"] == pytest.approx((0.633 + 0.693) / 2, abs=0.001)
    assert doc["roll_factor"]["min"] > 1.3  # the range of the counted steps
    assert any("1 end step(s) kept out of the median ρ" in n for n in doc["notes"])
    code, out, err = _run(capsys, "rollfactor", str(path))
    text = " ".join((out + err).split())
    assert code == 0 and "no: end step" in text and "1 end step(s) not counted in the median" in text


@pytest.mark.parametrize("folder,name,mass", WALKS[1:], ids=[f"{w[0]}/{w[1]}" for w in WALKS[1:]])
def test_real_walks_have_no_end_step(folder, name, mass):
    from gaitmodels.models.rocker.recording import analyse_recording

    a = analyse_recording(gm.read_trial(shared_data(folder, name), mass_kg=mass))
    assert not a.steps.end_step.any() and a.to_dict()["end_steps"]["count"] == 0


def test_the_crop_advice_keeps_the_walking_part_of_a_walk_then_run(treadmill_run, tmp_path, capsys):
    """camargo_treadmill walking (20–28 s) followed by the sped-up running of ``treadmill_run`` (10 s), one forces
    file: running in most steps, so refused with the crop advice; cropped to the walking part as advised
    (--end), it averages walking cycles."""
    walk = gm.read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot")).cropped(20.0, 28.0)
    run = gm.read_trial(treadmill_run)
    plates = []
    for a, b in zip(walk.plates, run.plates, strict=True):
        t_walk = a.time - a.time[0]
        t_run = b.time - b.time[0] + t_walk[-1] + 1.0 / a.rate_hz
        at = np.arange(0.0, t_run[-1], 1.0 / a.rate_hz)  # one rate: the run's samples resampled to the walk's
        force = np.vstack([a.force, np.column_stack([np.interp(at[len(t_walk):], t_run, b.force[:, k])
                                                     for k in range(3)])])
        cop = np.vstack([a.cop, np.column_stack([np.interp(at[len(t_walk):], t_run, b.cop[:, k])
                                                 for k in range(3)])])
        plates.append(ForcePlate(a.name, at[:len(force)], force[:len(at)], cop[:len(at)], a.rate_hz))
    mot = write_mot(tmp_path / "walk_then_run_grf.mot", plates)
    base = ["cycles", str(mot), "--mass", str(CAMARGO_MASS_KG), "--leg-length", "0.95"]
    code, _, err = _run(capsys, *base)
    err = " ".join(err.split())
    assert code == 2 and "this is running, not walking" in err and "--start/--end" in err, err
    code, out, err = _run(capsys, *base, "--end", "8.0", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["n_cycles"] >= 3 and 1.4 < doc["cycle_duration_s"] < 1.7  # camargo's first plateau (stride ~1.56 s)
