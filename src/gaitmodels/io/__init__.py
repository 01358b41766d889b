"""Readers and writers: real walking recordings → one lab-frame, SI :class:`~gaitmodels.trial.Trial`.

Formats: OpenSim ``.trc``/``.mot``/``.sto`` (:mod:`.trc`, :mod:`.mot`), C3D via ezc3d (:mod:`.c3d`), BMC/Cortex
``.forces`` (:mod:`.forces`), Fukuchi et al. 2018 WBDS text files and subject table (:mod:`.wbds`), a plain
time,vertical-force CSV (:mod:`.vgrf_csv`). Axes and units: :mod:`.frame`. Marker names: :mod:`gaitmodels.markers`
(core, shared with the gait and model layers).
"""

from gaitmodels.io.mot import write_mot
from gaitmodels.io.reader import detect_format, partner_file, read_trial
from gaitmodels.io.trc import LAB_TO_OPENSIM, write_trc
from gaitmodels.io.wbds import read_subjects_table
from gaitmodels.markers import DEFAULT_ALIASES, find_marker, get_marker, merge_aliases, normalise

__all__ = [
    "DEFAULT_ALIASES",
    "LAB_TO_OPENSIM",
    "detect_format",
    "find_marker",
    "get_marker",
    "merge_aliases",
    "normalise",
    "partner_file",
    "read_subjects_table",
    "read_trial",
    "write_mot",
    "write_trc",
]
