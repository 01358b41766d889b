"""A small SYNTHETIC data set in the WBDS layout, made by the package's own simulator (never real data).

Each subject is a periodic bipedal-SLIP walker (:class:`~gaitmodels.synthetic.SyntheticWalk`) with its own mass, leg
length and stiffness; each trial is that walker on a treadmill at one speed. Trials are written exactly as the
Fukuchi et al. 2018 files (``WBDSxxwalkTyymkr.txt`` + ``WBDSxxwalkTyygrf.txt``, 150 Hz markers in mm, 300 Hz
plates) with a subjects table ``WBDS_SYNTHETIC_subjects.csv`` and a ``SYNTHETIC_README.txt``, so a study reads
them like the real set. Speeds are Froude-scaled (v = v̂ √(ℓ0 / 1 m)) so every walker has a periodic gait.

Marker names follow the WBDS set where the synthetic marker exists (``R.ASIS``, ``R.PSIS``, ``R.Heel``,
``R.Ankle``, ``R.Knee``); the toe and hip-centre markers, which WBDS lacks, are ``R.MT2`` and ``R.HJC``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from gaitmodels.synthetic import FOOT_LENGTH_M, SYNTHETIC_LABEL, SyntheticWalk
from gaitmodels.trial import Markers, Subject

__all__ = ["SYNTHETIC_SUBJECTS", "SYNTHETIC_SPEEDS", "SyntheticSubject", "run_synthetic_study",
           "write_synthetic_wbds"]

_WBDS_NAMES = {"ASI": "ASIS", "PSI": "PSIS", "HEE": "Heel", "ANK": "Ankle", "KNE": "Knee", "TOE": "MT2",
               "HJC": "HJC"}  # fmt: skip


@dataclass(frozen=True)
class SyntheticSubject:
    """Walker parameters of one synthetic subject."""

    mass_kg: float
    leg_length_m: float
    stiffness_kn_per_m: float


SYNTHETIC_SUBJECTS = (SyntheticSubject(65.0, 0.90, 18.0), SyntheticSubject(80.0, 1.00, 20.0),
                      SyntheticSubject(95.0, 1.05, 24.0))  # fmt: skip
#: Trial label → Froude-scaled speed v̂ [m/s at ℓ0 = 1 m] (WBDS T-numbers are % of the preferred speed; here
#: T03/T05/T07 are simply slow/medium/fast).
SYNTHETIC_SPEEDS = {"T03": 1.0, "T05": 1.1, "T07": 1.2}


def _wbds_markers(markers: Markers) -> Markers:
    pos = {}
    for name, p in markers.positions.items():
        pos[f"{name[0]}.{_WBDS_NAMES.get(name[1:], name[1:])}"] = p
    return Markers(markers.time, pos, markers.rate_hz)


def write_synthetic_wbds(
    directory: str | Path,
    *,
    subjects: tuple[SyntheticSubject, ...] = SYNTHETIC_SUBJECTS,
    speeds: dict[str, float] | None = None,
    n_cycles: int = 14,
    corrupt: tuple[str, ...] = (),
    com_noise_m: float = 0.0005,
    force_noise_n: float = 3.0,
) -> list[Path]:
    """Write the SYNTHETIC WBDS-layout data set; returns the marker files (one per trial).

    Parameters
    ----------
    directory : folder to write (created).
    subjects : walkers; subject ``i`` (1-based) is ``WBDS{i:02d}``.
    speeds : trial label ``"Tyy"`` → Froude-scaled speed (default :data:`SYNTHETIC_SPEEDS`).
    n_cycles : gait cycles per trial (≥ 13 so the default 12-cycle steady window is found).
    corrupt : trial stems (``"WBDS02walkT05"``) whose force file is written truncated, to exercise the
        unprocessable path.
    com_noise_m, force_noise_n : measurement noise (SD) of the markers [m] and of each plate's force [N].
    """
    from gaitmodels.io.wbds import write_subjects_table, write_wbds_forces, write_wbds_markers
    from gaitmodels.synthetic import synthetic_trial

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    speeds = dict(SYNTHETIC_SPEEDS if speeds is None else speeds)
    table: dict[str, Subject] = {}
    belt: dict[str, dict[str, float]] = {}
    written = []
    for i, s in enumerate(subjects, start=1):
        key = f"WBDS{i:02d}"
        table[key] = Subject(mass_kg=s.mass_kg, leg_length_m=s.leg_length_m, foot_length_m=FOOT_LENGTH_M)
        belt[key] = {}
        for label, v_hat in speeds.items():
            walk = SyntheticWalk(mass_kg=s.mass_kg, rest_length_m=s.leg_length_m,
                                 stiffness_kn_per_m=s.stiffness_kn_per_m, speed_m_s=v_hat * np.sqrt(s.leg_length_m),
                                 n_cycles=n_cycles, marker_rate_hz=150.0, force_rate_hz=300.0,
                                 com_noise_m=com_noise_m, force_noise_n=force_noise_n,
                                 seed=1000 * i + int(label[1:]))
            trial, _ = synthetic_trial(walk)
            stem = f"{key}walk{label}"
            mkr = write_wbds_markers(directory / f"{stem}mkr.txt", _wbds_markers(trial.markers))
            plates = [replace(p, name=f"plate {k}") for k, p in enumerate(trial.plates, start=1)]
            grf = write_wbds_forces(directory / f"{stem}grf.txt", plates)
            if stem in corrupt:
                text = grf.read_text(encoding="utf-8")
                grf.write_text(text[: len(text) // 3].rsplit("\n", 1)[0] + "\n1e9\tgarbage\n", encoding="utf-8")
            belt[key][label] = round(float(trial.belt_speed_m_s), 6)
            written.append(mkr)
    write_subjects_table(directory / "WBDS_SYNTHETIC_subjects.csv", table, belt,
                         comment=f"{SYNTHETIC_LABEL} subjects generated by gaitmodels (not real people).")
    (directory / f"{SYNTHETIC_LABEL}_README.txt").write_text(
        f"{SYNTHETIC_LABEL} DATA — not recordings of people.\n"
        f"{len(subjects)} simulated bipedal-SLIP walkers x {len(speeds)} treadmill speeds, written by gaitmodels in "
        "the layout of the Fukuchi et al. 2018 walking data set (WBDS).\n"
        + "".join(f"WBDS{i:02d}: m = {s.mass_kg} kg, leg length {s.leg_length_m} m, k = {s.stiffness_kn_per_m} "
                  "kN/m\n" for i, s in enumerate(subjects, start=1)),
        encoding="utf-8",
    )
    return written


def run_synthetic_study(
    out: str | Path,
    *,
    analyses: tuple[str, ...] | None = None,
    workers: int | None = 2,
) -> dict:
    """Demo: write the SYNTHETIC WBDS data set to ``out/study-data`` and run the study into ``out/study.sqlite``
    (the caller writes the report, :func:`gaitmodels.report.build_study_report`). Rerunning reuses finished
    tasks. Returns a JSON-ready summary (counts, paths, ``"synthetic": True``)."""
    from gaitmodels.study.definition import load_definition
    from gaitmodels.study.execution import run_study

    out = Path(out)
    data = out / "study-data"
    if not (data / f"{SYNTHETIC_LABEL}_README.txt").is_file():
        write_synthetic_wbds(data)
    summary = run_study(load_definition(data, analyses=analyses), out / "study.sqlite", workers=workers)
    return {"synthetic": True, "data": str(data), "db": str(out / "study.sqlite"), "run": summary.to_dict()}
