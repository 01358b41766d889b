"""Marker names, in the core below every layer (the readers, the gait layer and the models use it).

One alias table: canonical marker names (Vicon Plug-in-Gait style) → the names real files use.

Names are compared after :func:`normalise` (lower case, without ``.``, ``_``, ``-`` and spaces), so ``R.ASIS``,
``RASI``, ``r.ASIS`` and ``R_ASIS`` all resolve to ``RASI``. Users extend the table per call with
``aliases={"RASI": ["MyRightASIS"]}`` (their names are tried first); there is no mutable global table.

Documented substitutes (the last candidates of an entry, used only when nothing better is present):

* ``SACR`` ← ``V.Sacral``/``VSAC`` (a single sacral marker stands for the PSIS midpoint);
* ``RTOE``/``LTOE`` ← ``R.MT2``/``L.MT2`` (second metatarsal head, ~3–5 cm behind the toe tip; the WBDS/BMC marker
  set has no toe marker), after toe-tip and toe markers;
* ``RHJC``/``LHJC`` ← ``R_HJC_reg`` (regression-estimated hip centre) after ``R_HJC``.

:func:`find_marker` returns the name actually found, so callers can report a substitution. :func:`toe_markers`
gives the marker(s) standing for the toe as a foot segment's distal end: the toe marker, else the midpoint of the
1st and 5th metatarsal heads (the WBDS marker set has ``R.MT1``/``R.MT5`` and no toe marker). Not for the foot
length: the metatarsal heads lie about a quarter of the foot length behind the toe tip.
"""

from __future__ import annotations

import re
from dataclasses import replace
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType

import numpy as np

from gaitmodels.errors import InvalidParameterError, MissingDataError
from gaitmodels.trial import Markers, Trial

__all__ = ["DEFAULT_ALIASES", "SIDE_PREFIX", "find_marker", "get_marker", "merge_aliases", "normalise", "toe_markers",
           "mean_position", "parse_alias", "with_canonical_names"]

#: The side names every layer uses, and the prefix of their canonical marker names (``LHEE``, ``RHEE``).
SIDE_PREFIX: Mapping[str, str] = MappingProxyType({"left": "L", "right": "R"})


def _left(right: Sequence[str]) -> tuple[str, ...]:
    """Right-side names → left-side names (first letter ``R``/``r`` → ``L``/``l``)."""
    return tuple({"R": "L", "r": "l"}.get(n[0], n[0]) + n[1:] for n in right)


# Right-side entries; the left entries are derived (first letter r → l). Order = preference.
_RIGHT: dict[str, tuple[str, ...]] = {
    "ASI": ("RASI", "RASIS", "R.ASIS", "r_asis"),
    "PSI": ("RPSI", "RPSIS", "R.PSIS", "r_psis"),
    "HEE": ("RHEE", "RHEEL", "R.Heel", "RCAL", "R_calc", "Rcalcn", "r_heel"),
    "TOE": ("RTOE", "R.Toe.Tip", "RToeTip", "R_toe", "RTOE_TIP", "R.Toe", "RMT2", "R.MT2", "R_2meta"),
    "MT1": ("RMT1", "R.MT1", "RMET1", "R1MT", "R_1meta", "RFMH"),
    "MT5": ("RMT5", "R.MT5", "RMET5", "R5MT", "R_5meta", "RVMH"),
    "ANK": ("RANK", "R.Ankle", "R.Ankle.Lat", "RLMAL", "R.Malleolus.Lat", "R_ankle", "RLM", "RLAT_MAL"),
    "MED": ("RMED", "RMMAL", "R.Ankle.Medial", "R.Ankle.Med", "R.Malleolus.Med", "R_mankle", "RMM", "RMED_MAL"),
    "KNE": ("RKNE", "R.Knee", "R.Knee.Lat", "RLFE", "RLEP", "RLKN", "RLFC", "R_knee", "RKNEE",
            "R.Femoral.Epicondyle.Lat"),
    "KNM": ("RKNM", "RKNEM", "R.Knee.Medial", "R.Knee.Med", "RMFE", "RMEP", "RMKN", "RMFC", "R_mknee"),
    "GTR": ("RGTR", "R.GTR", "RTRO", "R.Trochanter", "RGT", "R_GTR", "RTROC"),
    "HJC": ("RHJC", "R.HJC", "R_HJC", "RHIPJC", "R_HJC_reg"),
    "THI": ("RTHI", "R.Thigh", "R.Thigh.Front", "R_thigh1"),
    "SHN": ("RSHN", "RTIB", "R.Shank", "R.Shank.Front", "R_shank_antsup"),
}


def _build() -> Mapping[str, tuple[str, ...]]:
    table: dict[str, tuple[str, ...]] = {}
    for key, right in _RIGHT.items():
        table["R" + key] = right
        table["L" + key] = _left(right)
    table["SACR"] = ("SACR", "SACRUM", "V.Sacral", "VSAC", "VSACRAL", "S1", "MPSI")
    table["C7"] = ("C7", "CV7", "VC7")
    return MappingProxyType(table)


DEFAULT_ALIASES: Mapping[str, tuple[str, ...]] = _build()
"""Canonical name → candidate source names, in order of preference (read-only; extend with ``aliases=``)."""

_STRIP = re.compile(r"[._\-\s]+")


def normalise(name: str) -> str:
    """Marker name for comparison: lower case without ``.``, ``_``, ``-`` and whitespace (``R.ASIS`` → ``rasis``)."""
    return _STRIP.sub("", str(name)).lower()


def merge_aliases(extra: Mapping[str, Iterable[str]] | None) -> Mapping[str, tuple[str, ...]]:
    """The default table with the user's names tried first: ``{"RASI": ["MyPelvisR"]}``."""
    if not extra:
        return DEFAULT_ALIASES
    table = dict(DEFAULT_ALIASES)
    for canon, names in extra.items():
        names = (names,) if isinstance(names, str) else tuple(names)
        table[canon] = (*names, *table.get(canon, ()))
    return MappingProxyType(table)


def candidates(canonical: str, aliases: Mapping[str, Iterable[str]] | None = None) -> tuple[str, ...]:
    """Names tried for ``canonical``, in order: the user's aliases, then the defaults, then the name itself."""
    return tuple(dict.fromkeys((*merge_aliases(aliases).get(canonical, ()), canonical)))


def _names(markers: Markers | Mapping[str, object] | Iterable[str]) -> tuple[str, ...]:
    if isinstance(markers, Markers):
        return markers.names
    if isinstance(markers, Mapping):
        return tuple(markers)
    return tuple(markers)


def find_marker(
    markers: Markers | Mapping[str, object] | Iterable[str],
    canonical: str,
    aliases: Mapping[str, Iterable[str]] | None = None,
) -> str | None:
    """The source name of ``canonical`` (e.g. ``"RASI"`` → ``"R.ASIS"``), or None when absent.

    Parameters
    ----------
    markers : Markers, mapping of name → array, or iterable of names
    canonical : str
        A key of :data:`DEFAULT_ALIASES` (any other name is looked up as itself plus the user's aliases).
    aliases : mapping canonical → names, optional
        Extra names, tried before the defaults.
    """
    present = {}
    for n in _names(markers):
        present.setdefault(normalise(n), n)
    for cand in candidates(canonical, aliases):
        hit = present.get(normalise(cand))
        if hit is not None:
            return hit
    return None


def toe_markers(
    markers: Markers | Mapping[str, object] | Iterable[str],
    side: str,
    aliases: Mapping[str, Iterable[str]] | None = None,
) -> tuple[str, ...]:
    """Source names standing for the toe of foot ``side`` (``"R"`` or ``"L"``) as a segment's distal end: the toe
    marker (``TOE``, including its MT2 substitute), else the 1st and 5th metatarsal heads (their midpoint stands
    in); ``()`` when neither is present. Use :func:`mean_position` for the point."""
    toe = find_marker(markers, side + "TOE", aliases)
    if toe:
        return (toe,)
    heads = tuple(n for c in ("MT1", "MT5") if (n := find_marker(markers, side + c, aliases)))
    return heads if len(heads) == 2 else ()


def mean_position(markers: Markers, names: Sequence[str]) -> np.ndarray:
    """Mean ``(n, 3)`` position [m] of the named markers (NaN in a frame where any of them is missing)."""
    return np.mean([markers.positions[n] for n in names], axis=0)


def parse_alias(text: str) -> tuple[str, str]:
    """``"RASI=Hip_R_Front"`` (the command line's ``--alias``) → ``("RASI", "Hip_R_Front")``; the canonical name
    must be a key of :data:`DEFAULT_ALIASES`."""
    canonical, sep, name = (part.strip() for part in str(text).partition("="))
    if not sep or not canonical or not name:
        raise InvalidParameterError(f"--alias {text!r}: write CANONICAL=YOUR_NAME, e.g. RASI=Hip_R_Front")
    if canonical.upper() not in DEFAULT_ALIASES:
        raise InvalidParameterError(f"--alias {text!r}: {canonical!r} is not a canonical marker name; known: "
                                    f"{', '.join(DEFAULT_ALIASES)}")
    return canonical.upper(), name


def with_canonical_names(trial: Trial, mapping: Mapping[str, str]) -> Trial:
    """``trial`` with each marker named in ``mapping`` (canonical → source name, compared as :func:`normalise`
    does) renamed to its canonical name, so that every later step finds it, and a note saying so (the command
    line's ``--alias``; unchanged for an empty ``mapping``). A marker of the file that already stood for that
    canonical name is set aside (renamed ``"<name> (set aside by --alias)"``, said in the note): the alias chooses
    a substitute, e.g. a complete hip-joint centre for a gappy one. MissingDataError when a name is not in the
    file; InvalidParameterError when the trial has no markers."""
    if not mapping:
        return trial
    where, markers = trial.source, trial.markers
    if markers is None:
        raise InvalidParameterError(f"{where}: --alias renames markers, and this recording has none")
    present = {normalise(n): n for n in markers.names}
    renames, aside = {}, {}
    for canonical, name in mapping.items():
        src = present.get(normalise(name))
        if src is None:
            raise MissingDataError(f"{where}: --alias {canonical}={name}: no marker {name!r} in the file; markers "
                                   f"present: {', '.join(markers.names) or 'none'}")
        renames[src] = canonical
        targets = {normalise(c) for c in candidates(canonical)}
        for other in markers.names:  # a marker that would still be found for this canonical name
            if other != src and other not in renames and normalise(other) in targets:
                aside[other] = f"{other} (set aside by --alias)"
    positions = {renames.get(n, aside.get(n, n)): p for n, p in markers.positions.items()}
    note = ", ".join(f"{src} → {canonical}" for src, canonical in renames.items())
    if aside:
        note += "; set aside: " + ", ".join(aside)
    return replace(trial, markers=Markers(markers.time, positions, markers.rate_hz),
                   notes={**trial.notes, "aliases": f"renamed by --alias: {note}"})


def get_marker(
    markers: Markers,
    canonical: str,
    aliases: Mapping[str, Iterable[str]] | None = None,
    *,
    path: str | Path | None = None,
) -> np.ndarray:
    """Positions ``(n, 3)`` [m] of ``canonical``; :class:`MissingDataError` when absent or NaN in every frame.

    The message lists the names looked for, the names present and how to extend the table.
    """
    where = f"{path}: " if path is not None else ""
    name = find_marker(markers, canonical, aliases)
    if name is None:
        raise MissingDataError(
            f"{where}marker {canonical} not found; looked for {', '.join(candidates(canonical, aliases))} "
            f"(compared without case, '.', '_', '-', spaces); markers present: {', '.join(markers.names) or 'none'}. "
            f"If your file names it differently, pass --alias {canonical}=YourName "
            f"(Python: aliases={{'{canonical}': ['YourName']}})"
        )
    pos = markers.positions[name]
    if not np.isfinite(pos).any():
        raise MissingDataError(
            f"{where}marker {name} (for {canonical}) is missing (NaN) in every frame; re-label it in your "
            f"capture software or map another marker to {canonical} with --alias {canonical}=OtherName"
        )
    return pos
