"""Bad input → a specific GaitModelsError naming the file, the field and the fix; fuzzed files never crash."""

from __future__ import annotations

import io
import re
from pathlib import Path

import pytest
from conftest import shared_data
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitmodels.errors import DataFormatError, GaitModelsError, InvalidParameterError, UnitsError
from gaitmodels.io import read_trial
from gaitmodels.io.c3d import read_c3d
from gaitmodels.io.forces import read_forces
from gaitmodels.io.mot import read_mot
from gaitmodels.io.trc import read_trc
from gaitmodels.io.vgrf_csv import read_vgrf_csv
from gaitmodels.io.wbds import read_subjects_speeds, read_subjects_table, read_wbds_forces, read_wbds_markers

TRC = ("opensim_gait2354", "subject01_walk1.trc")


def _copy(src: Path, dst: Path, transform=lambda t: t) -> Path:
    dst.write_text(transform(src.read_text()))
    return dst


def test_empty_file(tmp_path):
    p = tmp_path / "walk.trc"
    p.write_text("")
    with pytest.raises(DataFormatError, match=r"walk\.trc.*empty"):
        read_trial(p)


def test_truncated_trc_names_numframes(tmp_path):
    """Rows cut mid-line, or a hole in the Time column, are a truncated file; whole rows fewer than NumFrames with
    a complete Time column are read (tests/test_io_readers.py)."""
    lines = shared_data(*TRC).read_text().splitlines()
    p = tmp_path / "cut.trc"
    p.write_text("\n".join(lines[:60]) + "\n" + lines[60][:40])
    with pytest.raises(DataFormatError, match=r"cut\.trc.*last marker data row has 5 of 125 columns.*cut off"):
        read_trial(p)
    p.write_text("\n".join(lines[:30] + lines[31:60]) + "\n")
    with pytest.raises(DataFormatError, match=r"cut\.trc: header field NumFrames says 151 frames but the file "
                                              r"holds 53 and its time column jumps from 0\.383 to 0\.417 s; the "
                                              r"file was cut off — re-export it"):
        read_trial(p)


def test_truncated_mid_row(tmp_path):
    text = shared_data("camargo_treadmill", "treadmill_01_01_grf.mot").read_text()[:20000]
    p = tmp_path / "cut_grf.mot"
    p.write_text(text.rsplit("\t", 5)[0])
    with pytest.raises(DataFormatError, match=r"cut_grf\.mot.*(cut off|nRows)"):
        read_trial(p)


def test_comma_separated_trc(tmp_path):
    p = _copy(shared_data(*TRC), tmp_path / "comma.trc", lambda t: t.replace("\t", ","))
    with pytest.raises(DataFormatError, match=r"comma\.trc.*tab-separated.*','"):
        read_trial(p)


def test_unknown_format(tmp_path):
    p = tmp_path / "notes.xyz"
    p.write_text("hello world\nnothing here\n")
    with pytest.raises(DataFormatError, match=r"notes\.xyz.*unknown format.*supported"):
        read_trial(p)


def test_missing_file(tmp_path):
    with pytest.raises(DataFormatError, match="no such file"):
        read_trial(tmp_path / "absent.trc")


def test_pelvis_900_m_is_a_units_error(tmp_path):
    p = _copy(shared_data(*TRC), tmp_path / "units.trc", lambda t: t.replace("\tmm\t", "\tm\t", 1))
    with pytest.raises(UnitsError, match=r"units\.trc.*pelvis.*1060 m.*units='mm'") as info:
        read_trial(p)
    assert "Units" in str(info.value) or "'m'" in str(info.value)
    assert read_trial(p, units="mm").markers is not None  # the suggested fix works


def test_wrong_vertical_axis_says_which_looks_vertical():
    with pytest.raises(UnitsError, match=r"Y looks vertical.*vertical_axis='y'"):
        read_trial(shared_data(*TRC), vertical_axis="z")
    with pytest.raises(UnitsError, match=r"vertical_axis='y'"):
        read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), vertical_axis="z")


def test_upside_down_forces(tmp_path):
    with pytest.raises(UnitsError, match=r"mostly negative.*vertical_axis='\+y'"):
        read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), vertical_axis="-y")


def test_cop_in_mm_declared_as_m():
    with pytest.raises(UnitsError, match=r"centre of pressure.*--units mm with a lone force file.*"
                                         r"units=\{'cop': 'mm'\}"):
        read_trial(shared_data("bmc_walk", "walk1.forces"), units={"cop": "m"})
    assert read_trial(shared_data("bmc_walk", "walk1.forces"), units={"cop": "mm"}).plates  # the advice works


def test_bad_number_names_file(tmp_path):
    p = _copy(shared_data("addbio_subject4", "walking4_grf.mot"), tmp_path / "bad_grf.mot",
              lambda t: t.replace("0.053828", "0.05x828", 1))  # fmt: skip
    with pytest.raises(DataFormatError, match=r"bad_grf\.mot.*numbers"):
        read_trial(p)


def test_bad_arguments():
    with pytest.raises(InvalidParameterError, match="forward"):
        read_trial(shared_data(*TRC), forward="up")
    with pytest.raises(InvalidParameterError, match="vertical axis"):
        read_trial(shared_data(*TRC), forward="y")
    with pytest.raises(InvalidParameterError, match="units="):
        read_trial(shared_data(*TRC), units={"marker": "mm"})


def test_forward_override():
    t = read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"), forward="+z")
    assert t.notes["forward"] == "given by forward= argument" and t.notes["source_axes"].endswith("forward +Z")


def test_subjects_table_missing_row_and_bad_mass(tmp_path):
    from gaitmodels.errors import MissingDataError

    with pytest.raises(MissingDataError, match="no row for trial"):
        read_trial(shared_data(*TRC), subjects_table=shared_data("wbds_format", "wbds_young_subjects.csv"))
    p = tmp_path / "s.csv"
    p.write_text("subject,mass_kg,leg_m\n1,-5,0.9\n")
    with pytest.raises(DataFormatError, match=r"s\.csv.*mass_kg.*> 0"):
        read_subjects_table(p)


# ---- fuzz: truncated, mutated and random input may raise only GaitModelsError ----

SEEDS = {
    "trc": (("addbio_subject4", "walking1.trc"), read_trc),
    "mot": (("addbio_subject4", "walking1_grf.mot"), read_mot),
    "forces": (("bmc_walk", "walk2.forces"), read_forces),
    "wbds_mkr": (("wbds_format", "WBDS01walkT05mkr_head.txt"), read_wbds_markers),
    "wbds_grf": (("wbds_format", "WBDS01walkT05grf_head.txt"), read_wbds_forces),
    "csv": (("gatk_vgrf", "example_vertical_grf.csv"), read_vgrf_csv),
    "c3d": (("c3d_gait", "Gait.c3d"), read_c3d),
}
SUFFIX = {"trc": ".trc", "mot": "_grf.mot", "forces": ".forces", "wbds_mkr": "WBDS01walkT05mkr.txt",
          "wbds_grf": "WBDS01walkT05grf.txt", "csv": ".csv", "c3d": ".c3d"}  # fmt: skip

_edit = st.tuples(st.floats(0, 1), st.binary(min_size=0, max_size=8), st.integers(0, 8))
_case = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1), st.just([])),
    st.tuples(st.just("mutate"), st.floats(0, 1), st.lists(_edit, min_size=1, max_size=6)),
    st.tuples(st.just("random"), st.binary(max_size=600), st.just([])),
    st.tuples(st.just("text"), st.text(max_size=300), st.just([])),
)


def _fuzzed(seed: bytes, case, *, keep_all: bool = False) -> bytes:
    kind, arg, edits = case
    if kind == "truncate":
        return seed[: int(arg * len(seed))]
    if kind == "random":
        return arg
    if kind == "text":
        return seed[:400] + arg.encode("utf-8", "replace")
    data = bytearray(seed if keep_all else seed[:30000])  # text seeds: keep the mutated files small and fast
    for where, new, drop in edits:
        i = int(where * len(data))
        data[i : i + drop] = new
    return bytes(data)


@pytest.mark.parametrize("fmt", [*SEEDS, "trc_tab_runs"])
def test_fuzz_reader_raises_only_package_errors(fmt, tmp_path_factory):
    if fmt == "trc_tab_runs":  # the Cortex/EVaRT header form: fields in runs of tabs and spaces
        from test_io_readers import _tab_run_header

        parts, reader = SEEDS["trc"]
        seed = _tab_run_header(shared_data(*parts).read_text()).encode()
        fmt = "trc"
    else:
        parts, reader = SEEDS[fmt]
        seed = shared_data(*parts).read_bytes()
    folder = tmp_path_factory.mktemp(f"fuzz_{fmt}")
    counter = iter(range(10**6))

    @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
    @given(case=_case)
    def run(case):
        name = SUFFIX[fmt] if fmt.startswith("wbds") else f"f{next(counter)}{SUFFIX[fmt]}"
        path = folder / name
        path.write_bytes(_fuzzed(seed, case, keep_all=fmt == "c3d"))
        for call in (reader, read_trial):
            try:
                call(path)
            except GaitModelsError:
                pass

    run()


_INFO_SEED = ("FileName,Subject,AgeGroup,Age,Height,Mass,Gender,LegLength,GaitSpeed(m/s)\n"
              + "".join(f"WBDS{n:02d}walkT0{t}{k}.txt,{n},Young,25,17{n},7{n}.5,{'MF'[n % 2]},0.9{n},1.{t}\n"
                        for n in range(1, 4) for t in range(1, 4) for k in ("mkr", "grf"))
              + "WBDS01static.c3d,1,Young,25,171,71.5,F,0.91,--\n")  # fmt: skip


@pytest.mark.parametrize("layout", ["subjects_csv", "wbds_info_csv", "wbds_info_xlsx"])
def test_fuzz_subject_tables_raise_only_package_errors(layout, tmp_path_factory):
    import pandas as pd

    folder = tmp_path_factory.mktemp(f"fuzz_{layout}")
    if layout == "subjects_csv":
        seed = shared_data("wbds_format", "wbds_young_subjects.csv").read_bytes()
    elif layout == "wbds_info_csv":
        seed = _INFO_SEED.encode()
    else:
        pd.read_csv(io.StringIO(_INFO_SEED), keep_default_na=False).to_excel(folder / "seed.xlsx", index=False)
        seed = (folder / "seed.xlsx").read_bytes()
    suffix = ".xlsx" if layout.endswith("xlsx") else ".csv"
    assert read_subjects_table(_write(folder / f"seed{suffix}", seed))  # the seed itself reads

    @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
    @given(case=_case)
    def run(case):
        path = _write(folder / f"WBDSinfo{suffix}", _fuzzed(seed, case, keep_all=True))
        try:
            read_subjects_table(path)
            read_subjects_speeds(path)
        except GaitModelsError:
            pass

    run()


def _write(path, data: bytes):
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("count", ["9" * 10_000, "５１", "²"])
def test_header_counts_that_are_no_numbers_are_ignored_not_a_traceback(count, tmp_path):
    # found by the fuzz long run (tests/test_fuzz.py): int() of a 10^4-digit or non-ASCII "digit" count raised
    lines = shared_data("addbio_subject4", "walking1.trc").read_text().split("\n")
    lines[2] = lines[2].replace("\t51\t", f"\t{count}\t", 1)
    path = tmp_path / "walking1.trc"
    path.write_text("\n".join(lines))
    rec = read_trc(path)
    assert len(rec.markers.positions) == 51 and "trc_header" not in rec.notes
    text = shared_data("addbio_subject4", "walking1_grf.mot").read_text()
    mot = tmp_path / "w_grf.mot"
    mot.write_text(re.sub(r"nRows=\d+", f"nRows={count}", text))
    assert len(read_mot(mot).plates) == 2


def test_a_force_no_walking_can_have_is_refused_with_the_plate(tmp_path):
    # found by the fuzz long run: a 1e308 N sample overflowed numpy's std while the walking direction was detected
    lines = shared_data("bmc_walk", "walk2.forces").read_text().split("\n")
    cells = lines[300].split("\t")
    cells[3] = "1e308"  # FZ1 of sample 296
    lines[300] = "\t".join(cells)
    path = tmp_path / "walk2.forces"
    path.write_text("\n".join(lines))
    with pytest.raises(UnitsError, match=r"walk2\.forces: plate 1 holds a force of 1e\+308 N, beyond any walking "
                                         r"force \(1e\+06 N\)"):
        read_trial(path)
