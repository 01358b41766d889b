"""The template fits on every shared recording and on SYNTHETIC gaits: the measurements behind the fit claims of
docs/methods.md ("Template models"). Run from the project root with ../shared beside it:

    python docs/fit_survey.py table                 # every variant on every target, both protocols (Markdown)
    python docs/fit_survey.py starts                # multi-start design against 20 random starts per fit
    python docs/fit_survey.py regulariser           # k̇ regulariser / DS k̇ bound trade-off of the varying fits

Targets (:func:`targets`): camargo_treadmill's steady windows (74.8 kg, L 0.95 m, GRF CoM), opensim_gait2354 walk1
(72.6 kg, L from the static trial), bmc_walk walk1/walk2 (mass ESTIMATED from walk1's force), addbio_subject4
walking1/2/4 (62.6 kg), c3d_gait Gait.c3d (mass ESTIMATED), and SYNTHETIC B-SLIP gaits made by the package.
A recording with no averageable cycle under a protocol is listed with the reason.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np

from gaitmodels.errors import GaitModelsError
from gaitmodels.gait.averaging import average_cycle
from gaitmodels.gait.cycles import CycleOptions, detect_gait_events, estimate_mass
from gaitmodels.io import read_trial
from gaitmodels.models.templates.fit import FitOptions, FitTarget, fit_template, protocol_cycle_options
from gaitmodels.trial import Trial

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def _with(trial: Trial, **subject: float) -> Trial:
    return trial.with_subject(replace(trial.subject, **subject))


def recordings() -> Iterator[tuple[str, Trial, dict]]:
    """(name, trial, average_cycle kwargs) of every shared recording a template can be fitted to."""
    camargo = _with(read_trial(DATA / "camargo_treadmill" / "treadmill_01_01_grf.mot"), mass_kg=74.8,
                    leg_length_m=0.95)
    n_windows = len(detect_gait_events(camargo, CycleOptions(min_cycles=12)).windows)
    for i in range(n_windows):
        yield f"camargo w{i + 1}", camargo, {"window": i, "min_cycles": 12}
    static = read_trial(DATA / "opensim_gait2354" / "subject01_static.trc")
    leg = float(np.mean([np.nanmean(static.markers.positions[n][:, 2]) for n in ("R.ASIS", "L.ASIS")]))
    yield "opensim walk1", _with(read_trial(DATA / "opensim_gait2354" / "subject01_walk1.trc"), mass_kg=72.6,
                                 leg_length_m=leg), {}
    bmc = DATA / "bmc_walk"
    walk1 = read_trial(bmc / "walk1.trc", forces=bmc / "walk1.forces")
    mass = estimate_mass(walk1, CycleOptions(min_cycles=1))[0]
    for k in (1, 2):
        yield f"bmc walk{k}", _with(read_trial(bmc / f"walk{k}.trc", forces=bmc / f"walk{k}.forces"),
                                    mass_kg=mass), {}
    for k in (1, 2, 4):
        yield f"addbio walking{k}", _with(read_trial(DATA / "addbio_subject4" / f"walking{k}.trc"),
                                          mass_kg=62.6), {}
    c3d = read_trial(DATA / "c3d_gait" / "Gait.c3d")
    c3d_mass = estimate_mass(c3d, CycleOptions(min_cycles=1))
    if c3d_mass is not None:
        yield "c3d Gait", _with(c3d, mass_kg=c3d_mass[0]), {}


def synthetic_targets() -> Iterator[tuple[str, FitTarget]]:
    """SYNTHETIC gaits (B-SLIP truth k, ℓ0 in the name) averaged as a recording is."""
    from gaitmodels.synthetic import SyntheticWalk, synthetic_trial

    for k, speed, angle in ((20.0, 1.1, 21.0), (15.0, 1.0, 19.0)):
        trial, _ = synthetic_trial(SyntheticWalk(stiffness_kn_per_m=k, speed_m_s=speed, touchdown_angle_deg=angle))
        yield f"SYNTHETIC k{k:.0f}", trial


def targets(protocol: str) -> Iterator[tuple[str, FitTarget | str]]:
    """(name, target) per recording under ``protocol``; the target is the reason text when none can be made."""
    for name, trial, kw in recordings():
        kw = dict(kw)
        opts = protocol_cycle_options(protocol)
        if "min_cycles" in kw:
            opts = replace(opts, min_cycles=kw.pop("min_cycles"))
        else:
            opts = replace(opts, min_cycles=1)
        try:
            yield name, FitTarget.from_average_cycle(average_cycle(trial, options=opts, **kw))
        except GaitModelsError as exc:
            yield name, f"no cycle: {exc}".splitlines()[0]
    for name, trial in synthetic_targets():
        opts = replace(protocol_cycle_options(protocol), min_cycles=1)
        yield name, FitTarget.from_average_cycle(average_cycle(trial, options=opts))


def main(argv: list[str]) -> None:
    what = argv[0] if argv else "table"
    if what == "list":
        for protocol in ("gaitmodels", "kelly2024"):
            for name, t in targets(protocol):
                print(protocol, name, t if isinstance(t, str) else f"T {t.cycle_time_s:.3f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
