"""Study reasons in the study's own terms: the command-line advice of a message turned into the manifest column
(or study option) that gives the same fix.

The readers and models speak to the command line (``pass --mass KG``); a study's trials are defined by a manifest
CSV, so a task's reason and notes say ``the manifest column mass_kg`` instead (issue 22). :data:`FLAG_FIXES` maps
each command-line option to its study equivalent; an option without one (``--start``) is said to have none.
"""

from __future__ import annotations

import re

__all__ = ["FLAG_FIXES", "study_advice"]

#: command-line option → its fix in a study: ``("column", name)`` a manifest column, ``("option", key)`` a study
#: option (``study run --option '*.KEY=VALUE'``), ``("none", text)`` no study equivalent (the text says what to do).
FLAG_FIXES: dict[str, tuple[str, str]] = {
    "--mass": ("column", "mass_kg"),
    "--leg-length": ("column", "leg_m"),
    "--foot-length": ("column", "foot_length_m"),
    "--belt-speed": ("column", "speed_m_s"),
    "--forces": ("column", "forces"),
    "--alias": ("column", "aliases"),
    "--sex": ("column", "sex"),
    "--subjects": ("column", "mass_kg, leg_m, foot_length_m, height_m, sex"),
    "--static": ("column", "leg_m and foot_length_m"),  # the lengths a standing trial would give
    "--vertical-axis": ("column", "vertical_axis"),
    "--units": ("column", "units"),
    "--forward": ("column", "forward"),
    "--mirror": ("column", "mirror"),
    "--no-mirror": ("column", "mirror"),
    "--treadmill": ("column", "treadmill"),
    "--overground": ("column", "treadmill"),
    "--com": ("option", "com"),
    "--shank-com": ("option", "shank_com"),
    "--window": ("option", "window"),
    "--max-gap": ("option", "max_gap_s"),
    "--min-cycles": ("option", "min_cycles"),
    "--require": ("option", "required_cycles"),
    "--protocol": ("option", "protocol"),
    "--relax-bound": ("option", "relax"),
    "--start": ("none", "a study reads whole files: crop the file"),
    "--end": ("none", "a study reads whole files: crop the file"),
}

_VALUE = r"(?:[ =](?!--)(?P<value>[^\s,;)]+))?"
_FLAG = re.compile(r"--(?P<flag>[a-z][a-z-]*)" + _VALUE)
_ALIASES = re.compile(r"--alias[ =][^\s,;)]*=[^\s,;)]+(?:\s+--alias[ =][^\s,;)]*=[^\s,;)]+)*")
_PYTHON = re.compile(r"\s*\((?:Python|or Python): [^()]*\)|[;,]?\s*Python: [^;().]*(?=[;)])")
_VERB = re.compile(r"\b(?:pass|give)\s+(?=--)")
_CROP = re.compile(r"--start ?/ ?--end|--start(?: \S+)? --end(?: \S+)?")
_METAVAR = re.compile(r"[A-Z][A-Z_/]*")  # KG, M, PATH, CSV, M_PER_S, NAME: a placeholder, not a value
_NUMBER = r"-?\d+(?:\.\d+)?"
_AXIS = r"[+-]?[xyz]"
#: the values an option takes (a word that matches none is the sentence going on: "pass --mass to use the force")
_VALUES = {"--mass": _NUMBER, "--leg-length": _NUMBER, "--foot-length": _NUMBER, "--belt-speed": _NUMBER,
           "--window": _NUMBER, "--max-gap": _NUMBER, "--min-cycles": _NUMBER, "--require": _NUMBER,
           "--vertical-axis": _AXIS, "--forward": _AXIS, "--units": r"mm|cm|m", "--sex": r"male|female",
           "--com": r"grf|pelvis|auto", "--shank-com": r"shank_foot|shank",
           "--protocol": r"gaitmodels|kelly2024", "--alias": r"\S*=\S+", "--relax-bound": r"[a-z_,]+"}


def _fix(match: re.Match[str]) -> str:
    flag, value = "--" + match["flag"], match["value"]
    if flag not in FLAG_FIXES:
        return match[0]  # a study option (--option) or one this table does not know: left as written
    kind, name = FLAG_FIXES[flag]
    rest = ""  # a following word that is no value of the option stays in the sentence
    if value and not _METAVAR.fullmatch(value) and not re.fullmatch(_VALUES.get(flag, r"(?!)"), value):
        rest, value = match[0][len(flag):], None
    given = value if value and not _METAVAR.fullmatch(value) else None
    if flag in ("--mirror", "--no-mirror"):
        given, value = ("true" if flag == "--mirror" else "false"), None
    if kind == "none":
        return name + rest
    if kind == "option":
        return f"the study option {name}" + (f"={given} (--option '*.{name}={given}')" if given else
                                             f" (--option '*.{name}=VALUE')") + rest
    column = "the manifest columns" if "," in name or " and " in name else "the manifest column"
    return f"{column} {name}" + (f" = {given}" if given else "") + rest


_SAME_FIX = re.compile(r"(the manifest column [a-z_]+) / \1")


def study_advice(text: str) -> str:
    """``text`` (a task's reason or note) with every command-line option it suggests replaced by the manifest
    column or study option that fixes the same thing (:data:`FLAG_FIXES`); Python-syntax hints are dropped.

    >>> study_advice("body mass unknown; pass --mass KG")
    'body mass unknown; set the manifest column mass_kg'
    """
    text = _PYTHON.sub("", text)
    text = _VERB.sub("set ", text)
    text = _CROP.sub(FLAG_FIXES["--start"][1], text)
    text = _ALIASES.sub(lambda m: "the manifest column aliases = "  # several --alias → one aliases cell
                        + "; ".join(re.findall(r"--alias[ =](\S+)", m[0])), text)
    return _SAME_FIX.sub(r"\1", _FLAG.sub(_fix, text))  # "--mirror / --no-mirror" → one column
