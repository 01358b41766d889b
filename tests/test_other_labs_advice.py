"""Every message's advice works (issue 22 item 7): each option a message names exists for the command that prints
it, in the command line's syntax, and running the suggested command line on a case built from the shared
recordings gets past the refusal. Derived files are written with the package's writers into tmp_path."""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_data

import gaitmodels as gm
from gaitmodels.cli import main
from gaitmodels.cli._common import cli_advice, command_options
from gaitmodels.io.trc import write_trc
from gaitmodels.trial import Markers

SRC = Path(__file__).resolve().parents[1] / "src" / "gaitmodels"
READERS = ("inspect", "cycles", "rollfactor", "stiffness", "fit", "analyse")
AVERAGING = ("cycles", "rollfactor", "stiffness", "fit", "analyse")
#: source module → the commands whose errors, notes or skip reasons can carry its messages
PRINTED_BY: dict[str, tuple[str, ...]] = {
    **{f"io/{p.name}": READERS for p in (SRC / "io").glob("*.py") if p.name not in ("files.py", "fetch.py")},
    **{f"gait/{m}.py": READERS for m in ("cycles", "events", "passes", "gait_type")},
    "markers.py": READERS, "trial.py": READERS, "gait/averaging.py": AVERAGING, "gait/com.py": AVERAGING,
    "gait/kinematics.py": AVERAGING, "models/mass_spring/recording.py": ("stiffness", "analyse"),
    "models/rocker/recording.py": ("rollfactor", "analyse"), "models/rocker/steps.py": ("rollfactor", "analyse"),
    "models/templates/target.py": ("fit", "analyse"), "report/recording.py": ("analyse",),
    "io/fetch.py": ("data fetch",),
}
#: (module, option, command) pairs a message names although the command lacks the option, and why it never prints
#: it there
UNREACHABLE: dict[tuple[str, str, str], str] = {
    **{("gait/cycles.py", "--min-cycles", c): "only a CycleOptions given in Python or by cycles --min-cycles"
       for c in READERS if c != "cycles"},
    **{("gait/averaging.py", "--require", c): "required_cycles > 1 only from cycles --require" for c in AVERAGING
       if c != "cycles"},
    ("gait/averaging.py", "--com", "stiffness"): "an alternative of a '; or' list, left out by cli_advice; the "
                                                 "pelvis-CoM refusals come first from the stiffness marker check",
    ("gait/averaging.py", "--belt-speed", "stiffness"): "the stiffness model needs pelvis markers and plates with "
                                                        "a centre of pressure, from which the belt speed is found",
    **{("io/fetch.py", o, "data fetch"): "in the `gaitmodels study run` command line it prints"
       for o in ("--subjects", "--mass", "--db")},
}
_FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")
_PYTHON_SYNTAX = re.compile(r"(?<![\w.-])[a-z_]+=(?:'|\"|\{|True\b|False\b|None\b|\.\.\.)")


def _messages(path: Path) -> list[str]:
    """The string literals of a module (f-strings with ``{}`` for their fields), docstrings left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and n.body
            and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    out = []
    for n in ast.walk(tree):
        if isinstance(n, ast.JoinedStr):
            out.append("".join(v.value if isinstance(v, ast.Constant) else "{}" for v in n.values))
        elif isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs:
            out.append(n.value)
    return out


def test_every_option_a_message_names_exists_for_the_command_that_prints_it():
    wrong = []
    for module, commands in PRINTED_BY.items():
        path = SRC / module
        if not path.exists():
            continue
        for text in _messages(path):
            for cmd, args in re.findall(r"`gaitmodels ([a-z]+(?: [a-z]+)?) ([^`]*)`", text):  # a named command line
                wrong += [(module, o, cmd) for o in _FLAG.findall(args) if o not in command_options(cmd.split())]
            text = re.sub(r"`gaitmodels [^`]*`", "", text)
            for cmd in commands:
                shown = cli_advice(text, command_options(cmd.split()))
                wrong += [(module, o, cmd) for o in _FLAG.findall(shown)
                          if o not in command_options(cmd.split()) and (module, o, cmd) not in UNREACHABLE]
                if _PYTHON_SYNTAX.search(shown) and _FLAG.search(shown):  # advice for the CLI in Python's syntax
                    wrong.append((module, shown, cmd))
    assert not wrong, sorted(set(wrong))


def test_cli_advice_keeps_the_command_line_syntax_only():
    opts = command_options(["stiffness"])
    assert cli_advice("raise it: --max-gap 0.13 (Python: max_gap_s=0.13); or use the GRF CoM (--com grf)", opts) \
        == "raise it: --max-gap 0.13"
    assert cli_advice("pass --leg-length M (Python: average_cycle(..., com_height_m=H))", opts) \
        == "pass --leg-length M"
    assert cli_advice("(--units, --vertical-axis; Python: units=, vertical_axis=)", opts) == "(--units, --vertical-axis)"
    assert cli_advice("pass --units mm (or m, cm; Python: read_trial(..., units='mm'))", opts) \
        == "pass --units mm (or m, cm)"
    assert command_options(["study"]) == set() and "--shank-com" in opts


# --- the advice run on cases built from the shared recordings ----------------------------------------------------


def _trc(src: Path, out: Path, gaps: dict[str, tuple[float, float]] | None = None,
         rename: dict[str, str] | None = None) -> Path:
    """``src``'s markers with NaN in a marker over (t0, t1) and markers renamed, written as a TRC to ``out``."""
    m = gm.read_trial(src).markers
    pos = {}
    for name, p in m.positions.items():
        p = p.copy()
        if name in (gaps or {}):
            t0, t1 = gaps[name]
            p[(m.time > t0) & (m.time < t1)] = np.nan
        pos[(rename or {}).get(name, name)] = p
    return write_trc(out, Markers(m.time, pos, m.rate_hz))


def _run(capsys, *args: object) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, " ".join(out.err.split())  # the console's line breaks undone


def _advised(message: str, flag: str) -> list[str]:
    """The ``--flag VALUE`` occurrences the message suggests, as arguments (repeated flags all kept)."""
    found = re.findall(rf"(?<![\w-]){flag} ([^\s,;)]+)", message)
    assert found, f"{flag} not suggested: {message}"
    assert not re.search(r"Python", message), message  # the CLI shows its own syntax only
    return [a for value in found for a in (flag, value)]


ADDBIO = ("addbio_subject4", "walking4.trc")
ADDBIO_FORCES = ("addbio_subject4", "walking4_grf.mot")


@pytest.mark.parametrize("command", ["cycles", "stiffness"])
def test_max_gap_advice_bridges_the_gap(command, tmp_path, capsys):
    gappy = _trc(shared_data(*ADDBIO), tmp_path / "walking4.trc", {"r.ASIS": (0.5, 0.62)})
    base = (command, gappy, "--forces", shared_data(*ADDBIO_FORCES), "--mass", 62.6)
    code, _, err = _run(capsys, *base)
    assert code == 2 and "--com" not in err, err
    code, out, err = _run(capsys, *base, *_advised(err, "--max-gap"), "--json")
    assert code == 0, err
    assert json.loads(out)


@pytest.fixture
def gait2354_gap(tmp_path: Path) -> tuple[Path, Path]:
    """gait2354 with a 0.2 s R.ASIS gap inside its one cycle (0.61–1.84 s), whose stances are on the plates."""
    src = shared_data("opensim_gait2354", "subject01_walk1.trc")
    return (_trc(src, tmp_path / "subject01_walk1.trc", {"R.ASIS": (1.0, 1.2)}),
            shared_data("opensim_gait2354", "subject01_walk1_grf.mot"))


def test_rollfactor_com_advice_averages_a_cycle(gait2354_gap, capsys):
    trc, forces = gait2354_gap
    base = ("rollfactor", trc, "--forces", forces, "--mass", 72.6)
    code, _, err = _run(capsys, *base)
    assert code == 0 and "no averaged cycle" in err, err  # the note: events alone
    code, out, err = _run(capsys, *base, *_advised(err, "--com"), "--json")
    assert code == 0, err
    assert not any("no averaged cycle" in n for n in json.loads(out)["notes"])


def test_analyse_com_advice_gets_past_the_refusal(gait2354_gap, tmp_path, capsys):
    trc, forces = gait2354_gap
    base = ("analyse", trc, "--forces", forces, "--mass", 72.6, "--out", tmp_path / "out", "--bootstrap", 0)
    code, _, err = _run(capsys, *base)
    assert code == 2, err
    code, out, err = _run(capsys, *base, *_advised(err, "--com"), "--json")
    assert code == 0, err
    assert json.loads(out)["cycles"]["com_method"] == "grf"


def test_analyse_sex_advice_is_an_option_of_analyse(tmp_path, capsys):
    base = ("analyse", shared_data(*ADDBIO), "--mass", 62.6, "--bootstrap", 0, "--json")
    code, out, err = _run(capsys, *base, "--out", tmp_path / "a")
    assert code == 0, err
    note = next(n for n in json.loads(out)["stiffness"]["subject"]["notes"] if "sex not given" in n)
    code, out, err = _run(capsys, *base, "--out", tmp_path / "b", *_advised(note, "--sex"))
    assert code == 0, err
    doc = json.loads(out)
    assert not any("sex not given" in n for n in doc["stiffness"]["subject"]["notes"])
    assert doc["stiffness"]["subject"]["inputs"]["sex"] == doc["stiffness"]["universal"]["inputs"]["sex"] == "female"


@pytest.fixture
def addbio_no_heels(tmp_path: Path) -> Path:
    """addbio walking4 with its heel markers renamed out of every alias table (r_calc → r_heelX)."""
    return _trc(shared_data(*ADDBIO), tmp_path / "walking4.trc",
                rename={"r_calc": "r_heelX", "L_calc": "L_heelX"})


ALIASES = ("--alias", "RHEE=r_heelX", "--alias", "LHEE=L_heelX")


def test_stiffness_heel_alias_advice_finds_the_heels(addbio_no_heels, capsys):
    base = ("stiffness", addbio_no_heels, "--forces", shared_data(*ADDBIO_FORCES), "--mass", 62.6)
    code, _, err = _run(capsys, *base)
    assert code == 2 and "LHEE, RHEE" in err and "--alias" in err and "Python" not in err, err
    code, _, err = _run(capsys, *base, *ALIASES, "--json")
    assert code == 0, err


def test_stiffness_shank_com_advice_does_without_the_toe_markers(tmp_path, capsys):
    # bmc walk1's metatarsal markers renamed: the foot CoM is unknown, the shank alone is not
    src = shared_data("bmc_walk", "walk1.trc")
    trc = _trc(src, tmp_path / "walk1.trc", rename={f"{s}.MT{k}": f"{s}.MX{k}" for s in "RL" for k in (1, 2, 5)})
    base = ("stiffness", trc, "--forces", shared_data("bmc_walk", "walk1.forces"), "--mass", 72.5)
    code, _, err = _run(capsys, *base)
    assert code == 2 and "RTOE" in err, err
    code, out, err = _run(capsys, *base, *_advised(err, "--shank-com"), "--json")
    assert code == 0, err
    assert json.loads(out)["knee_stiffness_n_per_m"]


def _alias_args(message: str) -> list[str]:
    """The message's ``--alias CANONICAL=NAME`` with NAME the renamed heel marker."""
    canon = re.findall(r"--alias ([RL]HEE)=NAME", message)
    assert set(canon) == {"RHEE", "LHEE"}, message
    return [a for c in canon for a in ("--alias", f"{c}={'r' if c == 'RHEE' else 'L'}_heelX")]


@pytest.mark.parametrize("with_forces", [False, True])
def test_rollfactor_heel_alias_advice_finds_the_heels(with_forces, addbio_no_heels, capsys):
    # markers alone: no heel strikes; with the forces: heel strikes from the plates, but no foot length
    base = ("rollfactor", addbio_no_heels, "--mass", 62.6,
            *(("--forces", shared_data(*ADDBIO_FORCES)) if with_forces else ()))
    code, _, err = _run(capsys, *base)
    assert code == 2, err
    assert "Python" not in err
    code, out, err = _run(capsys, *base, *_alias_args(err), "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["n_steps"] > 0 and doc["parameters"]["foot_length_m"] == pytest.approx(0.22, abs=0.01)


def test_mass_advice_gives_the_estimate(capsys):
    base = ("cycles", shared_data("bmc_walk", "walk1.trc"))
    code, _, err = _run(capsys, *base)
    assert code == 2, err
    code, out, err = _run(capsys, *base, *_advised(err, "--mass"), "--json")
    assert code == 0, err


def test_leg_length_advice_sets_the_grf_com_height(capsys):
    base = ("cycles", shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), "--mass", 74.8)
    code, _, err = _run(capsys, *base)
    assert code == 2, err
    value = _advised(err, "--leg-length")
    assert value == ["--leg-length", "M"]  # a placeholder: the subject's own leg length
    code, out, err = _run(capsys, *base, "--leg-length", 0.95, "--json")
    assert code == 0, err


def test_units_advice_reads_a_trc_without_units(tmp_path, capsys):
    src = _trc(shared_data("bmc_walk", "walk1.trc"), tmp_path / "walk1.trc")
    lines = src.read_text(encoding="utf-8").splitlines(keepends=True)
    fields, values = lines[1].rstrip("\r\n").split("\t"), lines[2].rstrip("\r\n").split("\t")
    keep = [i for i, f in enumerate(fields) if f != "Units"]
    lines[1] = "\t".join(fields[i] for i in keep) + "\n"
    lines[2] = "\t".join(values[i] for i in keep) + "\n"
    src.write_text("".join(lines), encoding="utf-8")
    code, _, err = _run(capsys, "inspect", src)
    assert code == 2, err
    code, _, err = _run(capsys, "inspect", src, *_advised(err, "--units"))
    assert code == 0, err



def test_forward_advice_sets_the_walking_direction(tmp_path, capsys):
    """A standing trial (no forces beside it) shows no walking direction: the note says ASSUMED and names --forward,
    which decides it."""
    static = tmp_path / "static.trc"
    static.write_bytes(shared_data("opensim_gait2354", "subject01_static.trc").read_bytes())
    code, out, err = _run(capsys, "inspect", static, "--json")
    assert code == 0, err
    note = json.loads(out)["notes"]["forward"]
    assert note.startswith("ASSUMED") and "--forward" in note
    code, out, err = _run(capsys, "inspect", static, "--forward", "-z", "--json")
    notes = json.loads(out)["notes"]
    assert code == 0 and notes["forward"] == "given by forward= argument" and "forward -Z" in notes["source_axes"]


def _no_toes(tmp_path: Path) -> Path:
    """addbio walking4 without its toe markers: no foot length from the markers."""
    src = shared_data(*ADDBIO)
    m = gm.read_trial(src).markers
    toes = [n for n in m.names if "toe" in n.lower()]
    assert toes
    return write_trc(tmp_path / "walking4.trc", Markers(m.time, {n: p for n, p in m.positions.items()
                                                                 if n not in toes}, m.rate_hz))


@pytest.mark.parametrize("flag", ["--foot-length", "--static"])
def test_rollfactor_foot_length_advice_gives_a_roll_factor(flag, tmp_path, capsys):
    """No toe markers: the roll factor's refusal names --foot-length and --static; each gives the roll factor, and
    the standing trial's foot (opensim static, heel to toe tip) is the subject's own."""
    base = ("rollfactor", _no_toes(tmp_path), "--forces", shared_data(*ADDBIO_FORCES), "--mass", 62.6)
    code, _, err = _run(capsys, *base)
    assert code == 2 and "foot length unknown" in err, err
    assert "--foot-length M" in err and "--static PATH" in err
    value = "0.25" if flag == "--foot-length" else str(shared_data("opensim_gait2354", "subject01_static.trc"))
    code, out, err = _run(capsys, *base, flag, value, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert 1.0 < doc["roll_factor"]["median"] < 3.0


def test_forces_advice_pairs_the_file_it_names(tmp_path, capsys):
    """Two force files beside a markers file, neither named after it: markers only, and the note names --forces;
    given, the plates are read."""
    trc = write_trc(tmp_path / "trial.trc", gm.read_trial(shared_data("bmc_walk", "walk1.trc")).markers)
    for name in ("plates_a.forces", "plates_b.forces"):
        (tmp_path / name).write_bytes(shared_data("bmc_walk", "walk1.forces").read_bytes())
    code, out, err = _run(capsys, "inspect", trc, "--json")
    doc = json.loads(out)
    assert code == 0 and "--forces FILE" in doc["notes"]["partner"] and not doc.get("plates")
    code, out, err = _run(capsys, "inspect", trc, "--forces", tmp_path / "plates_a.forces", "--json")
    doc = json.loads(out)
    assert code == 0 and len(doc["plates"]) == 7, err
