"""What a template fit needs from the data: :class:`FitTarget`, from an averaged human cycle or a synthetic
recording (Kelly & Wensing 2024 §2.2: the CoM as Fourier series, the phase durations, mass, leg length, and the
per-foot vertical GRF that scores the fit)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitmodels._repr import short_repr
from gaitmodels.constants import G
from gaitmodels.errors import InsufficientDataError, InvalidParameterError, MissingDataError
from gaitmodels.gait.fourier import FourierSeries, fit_fourier


@dataclass(frozen=True)
class FitTarget:
    """The human data a template fit needs (one averaged gait cycle from heel strike of foot A).

    Attributes
    ----------
    com_fourier_x : FourierSeries
        Fore-aft CoM [m] vs time since heel strike [s]: linear + 8 harmonics (belt frame on a treadmill).
    com_fourier_z : FourierSeries
        Vertical CoM [m] (absolute height), 8 harmonics.
    cycle_time_s : float
    phase_durations_s : (4,) array (DS1, SS1, DS2, SS2) [s]
    mass_kg, leg_length_m : float
    speed_m_s : float
        Mean walking speed (belt speed on a treadmill).
    belt_speed_m_s : float or None
    force_time_s : (m,) array or None
        Times of the measured per-foot vertical GRF, 0 … cycle_time_s.
    force_z_n, force_z_sd_n : (m, 2) arrays or None
        Mean and SD of the measured vertical GRF, columns (foot A = lead foot, foot B).
    com_time_s, com_mean_m, com_sd_m : arrays or None
        The averaged CoM samples (n,) and (n, 2) (x, z) mean ± SD, for figures.
    label : str
    notes : tuple of str
    """

    __repr__ = short_repr

    com_fourier_x: FourierSeries
    com_fourier_z: FourierSeries
    cycle_time_s: float
    phase_durations_s: np.ndarray
    mass_kg: float
    leg_length_m: float
    speed_m_s: float
    belt_speed_m_s: float | None = None
    force_time_s: np.ndarray | None = None
    force_z_n: np.ndarray | None = None
    force_z_sd_n: np.ndarray | None = None
    com_time_s: np.ndarray | None = None
    com_mean_m: np.ndarray | None = None
    com_sd_m: np.ndarray | None = None
    label: str = ""
    notes: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        lab = self.label or "fit target"
        for name, unit, flag in (("mass_kg", "kg", "--mass"), ("leg_length_m", "m", "--leg-length")):
            value = getattr(self, name)
            if value is None:
                raise MissingDataError(f"{lab}: {name} is unknown; the template fit needs it (pass {flag})")
            if not (np.isfinite(value) and value > 0):
                raise InvalidParameterError(f"{lab}: {name} must be a positive number of {unit}, got {value!r}")
        durations = np.asarray(self.phase_durations_s, dtype=float)
        object.__setattr__(self, "phase_durations_s", durations)
        if not 0.4 <= self.cycle_time_s <= 3.0:
            raise InsufficientDataError(
                f"{lab}: gait cycle of {self.cycle_time_s:.3f} s is outside 0.4–3 s; a template fit needs one full "
                "walking cycle (heel strike to heel strike of the same foot)")
        if durations.shape != (4,) or not np.all(np.isfinite(durations)):
            raise InvalidParameterError(f"{lab}: need four finite phase durations (DS1, SS1, DS2, SS2)")
        if durations[0] < 0.01 or durations[2] < 0.01:
            raise InsufficientDataError(
                f"{lab}: double support of {durations[0]:.3f}/{durations[2]:.3f} s — the walking templates need two "
                "double-support phases (≥ 10 ms each); this cycle looks like running or mislabelled events")
        if np.any(durations[[1, 3]] < 0.05):
            raise InsufficientDataError(f"{lab}: single support shorter than 50 ms ({durations}); not walking")
        if abs(durations.sum() - self.cycle_time_s) > 0.05 * self.cycle_time_s:
            raise InvalidParameterError(
                f"{lab}: phase durations sum to {durations.sum():.3f} s "
                f"but the cycle lasts {self.cycle_time_s:.3f} s")
        t = np.linspace(0.0, self.cycle_time_s, 501)
        z_range = float(np.ptp(self.com_fourier_z(t)))
        if z_range < 0.005 or z_range > 0.3:
            raise InsufficientDataError(
                f"{lab}: vertical CoM excursion {100 * z_range:.2f} cm is outside 0.5–30 cm; no walking template can "
                "follow it (check the CoM source and units)")
        if not 0.1 <= self.speed_m_s <= 4.0:
            raise InsufficientDataError(
                f"{lab}: mean walking speed {self.speed_m_s:.3f} m/s is outside 0.1–4 m/s; check the belt speed")

    @property
    def weight_n(self) -> float:
        return self.mass_kg * G

    @classmethod
    def from_average_cycle(cls, avg: Any) -> FitTarget:
        """From an :class:`~gaitmodels.gait.averaging.AverageCycle`; foot A = ``avg.lead_foot``.

        The leg length is the subject's, else the gait layer's from the markers
        (:func:`gaitmodels.gait.kinematics.leg_length`, said in the notes). Raises MissingDataError when the mass is
        unknown, or the leg length is neither known nor derivable.
        """
        from gaitmodels.gait.kinematics import leg_length

        label = str(avg.source)
        if avg.subject.mass_kg is None:
            raise MissingDataError(f"{label}: subject mass_kg is unknown; the template fit needs it (pass --mass or "
                                   "a subjects table)")
        length = leg_length(avg.subject, cycle=avg)  # the subject's, else the gait layer's from the markers
        if length is None:
            raise MissingDataError(f"{label}: subject leg_length_m is unknown and no hip or ASIS/malleolus markers "
                                   "give it; the template fit needs it (pass --leg-length or a subjects table)")
        derived = () if avg.subject.leg_length_m is not None else (
            f"leg length {length.value_m:.3f} m derived from the {length.source}",)
        feet = (avg.lead_foot, avg.other_foot)
        has_force = all(f in avg.force_z for f in feet)
        return cls(
            com_fourier_x=avg.com_fourier_x, com_fourier_z=avg.com_fourier_z, cycle_time_s=float(avg.duration_s),
            phase_durations_s=np.asarray(avg.phase_durations_s, float), mass_kg=float(avg.subject.mass_kg),
            leg_length_m=float(length.value_m), speed_m_s=float(avg.speed_m_s),
            belt_speed_m_s=None if avg.belt_speed is None else avg.belt_speed.value_m_s,
            force_time_s=avg.time if has_force else None,
            force_z_n=np.column_stack([avg.force_z[f].mean for f in feet]) if has_force else None,
            force_z_sd_n=np.column_stack([avg.force_z[f].sd for f in feet]) if has_force else None,
            com_time_s=avg.time, com_mean_m=np.column_stack([avg.com_x.mean, avg.com_z.mean]),
            com_sd_m=np.column_stack([avg.com_x.sd, avg.com_z.sd]), label=label,
            notes=tuple(avg.notes) + derived + ((f"foot A = {avg.lead_foot}",) if has_force else
                                                ("no per-foot force",)),
        )

    @classmethod
    def from_recording(cls, rec: Any, *, n_points: int = 1001, leg_length_m: float | None = None) -> FitTarget:
        """From a :class:`~.synthetic.SyntheticRecording`: fold its complete cycles (heel strikes of A in its events).

        The CoM Fourier fits are least squares over every sample of the complete cycles (belt frame, linear + 8
        harmonics fore-aft); the per-foot vertical force is resampled per cycle and averaged (mean ± SD).
        ``leg_length_m`` defaults to the generating gait's rest length.
        """
        strikes = np.array([e.time_s for e in rec.events if e.leg == "A" and e.kind == "touchdown"])
        if len(strikes) < 2:
            raise InsufficientDataError("synthetic recording holds no complete gait cycle (two heel strikes of A)")
        cycles, phases = [], []
        for t0, t1 in zip(strikes[:-1], strikes[1:]):
            inside = [e for e in rec.events if t0 < e.time_s < t1]
            kinds = [(e.leg, e.kind) for e in inside]
            if kinds == [("B", "liftoff"), ("B", "touchdown"), ("A", "liftoff")]:
                marks = np.array([t0] + [e.time_s for e in inside] + [t1])
                cycles.append((t0, t1))
                phases.append(np.diff(marks))
        if not cycles:
            raise InsufficientDataError("synthetic recording: no cycle with the event order TD_A, LO_B, TD_B, LO_A")
        period = float(np.mean([t1 - t0 for t0, t1 in cycles]))
        start, end = cycles[0][0], cycles[-1][1]
        sel = (rec.time_com_s >= start) & (rec.time_com_s <= end)
        t = rec.time_com_s[sel] - start
        x = rec.com[sel, 0] + rec.belt_speed_m_per_s * rec.time_com_s[sel]
        fx = fit_fourier(t, x - x[0], period, 8, linear=True)
        fz = fit_fourier(t, rec.com[sel, 1], period, 8)
        grid = np.linspace(0.0, period, n_points)
        forces = np.array([[np.interp(t0 + grid * (t1 - t0) / period, rec.time_force_s, rec.grf_z[:, k])
                            for k in range(2)] for t0, t1 in cycles]).transpose(0, 2, 1)
        sd = forces.std(axis=0, ddof=1) if len(cycles) > 1 else np.zeros_like(forces[0])
        return cls(
            com_fourier_x=fx, com_fourier_z=fz, cycle_time_s=period, phase_durations_s=np.mean(phases, axis=0),
            mass_kg=rec.mass_kg, leg_length_m=rec.rest_length_m if leg_length_m is None else leg_length_m,
            speed_m_s=float(fx.slope), belt_speed_m_s=rec.belt_speed_m_per_s or None,
            force_time_s=grid, force_z_n=forces.mean(axis=0), force_z_sd_n=sd,
            com_time_s=grid, com_mean_m=np.column_stack([fx(grid), fz(grid)]), com_sd_m=np.zeros((n_points, 2)),
            label="synthetic recording", notes=(f"{len(cycles)} synthetic cycles",),
        )
