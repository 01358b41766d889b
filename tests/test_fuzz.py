"""Fuzzing every reader with our own byte/line mutator over the shared recordings (issue 12).

Each reader gets mutants of a real file (bytes flipped, inserted or cut; lines dropped, doubled, swapped, repeated
or spliced; fields replaced by hostile tokens such as ``1e400``, ``nan``, NUL, 10⁴ digits, a lone quote) and must
either read it or raise an error of the :class:`~gaitmodels.errors.GaitModelsError` family, within 10 s per input.

The default run is a fast CI subset (a few dozen inputs per reader). The long run is opt-in::

    GAITMODELS_FUZZ_N=10000 python -m pytest -q -s tests/test_fuzz.py       # 10^4 inputs per reader

and prints, per reader, the inputs, the exceptions outside the family (with the type, message and mutant kept in
``GAITMODELS_FUZZ_KEEP`` if set), the longest time per input and the peak memory (this process and the C3D child
processes); ``GAITMODELS_FUZZ_REPORT=FILE`` also writes the figures as JSON. The figures are in docs/methods.md
("Hostile inputs").
"""

from __future__ import annotations

import json
import os
import random
import resource
import signal
import time
import traceback
from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import shared_data

from gaitmodels.errors import GaitModelsError
from gaitmodels.io import read_trial
from gaitmodels.io.c3d import read_c3d
from gaitmodels.io.forces import read_forces
from gaitmodels.io.mot import read_mot
from gaitmodels.io.trc import read_trc
from gaitmodels.io.vgrf_csv import read_vgrf_csv
from gaitmodels.io.wbds import read_subjects_speeds, read_subjects_table, read_wbds_forces, read_wbds_markers
from gaitmodels.study.definition import load_definition

N = int(os.environ.get("GAITMODELS_FUZZ_N", "0") or 0)
LONG = N > 0
TIME_LIMIT_S = 10.0
TOKENS = [b"nan", b"NaN", b"inf", b"-inf", b"1e400", b"-1e400", b"1e308", b"-0", b"0", b"", b"\x00", b"\xff\xfe",
          b"\xe9", b"9" * 10_000, b"\t", b",", b";", b" ", b"\r", b'"', b"'", b"#", b"endheader", b"PathFileType",
          b"Time", b"-", b"e", b".", b"18446744073709551617", b"\xef\xbb\xbf", b"$\\undefinedmacro{0}$",
          b"<script>", b"../../x", "µ".encode()]


def mutate(seed: bytes, rng: random.Random) -> bytes:
    """One to three random edits of ``seed``: byte level (flip, insert a token, cut, truncate) or line level (drop,
    double, swap, repeat up to 200 times, splice, replace one tab/comma field with a token)."""
    data = bytearray(seed)
    for _ in range(rng.randint(1, 3)):
        op = rng.randrange(10)
        n = len(data)
        if op == 0 and n:  # flip bytes
            for _ in range(rng.randint(1, 8)):
                data[rng.randrange(n)] = rng.randrange(256)
        elif op == 1:  # insert a token
            i = rng.randint(0, n)
            data[i:i] = rng.choice(TOKENS)
        elif op == 2 and n:  # cut a range
            i = rng.randrange(n)
            del data[i : i + rng.randint(1, 64)]
        elif op == 3:  # truncate
            del data[rng.randint(0, n) :]
        else:
            lines = bytes(data).split(b"\n")
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            head = rng.random() < 0.5  # often hit the header, where the structure is
            if head:
                i, j = i % min(len(lines), 8), j % min(len(lines), 8)
            if op == 4:
                del lines[i]
            elif op == 5:
                lines.insert(i, lines[i])
            elif op == 6:
                lines[i], lines[j] = lines[j], lines[i]
            elif op == 7:
                lines[i:i] = [lines[i]] * rng.randint(2, 200)
            elif op == 8:
                sep = b"\t" if b"\t" in lines[i] else b","
                fields = lines[i].split(sep)
                fields[rng.randrange(len(fields))] = rng.choice(TOKENS)
                lines[i] = sep.join(fields)
            else:
                lines[i] = lines[j] + rng.choice(TOKENS) + lines[i]
            data = bytearray(b"\n".join(lines))
    return bytes(data)


def _manifest_seed() -> bytes:
    rows = [("addbio_subject4", "walking4.trc", "62.6", "0.88"), ("bmc_walk", "walk1.trc", "70", "0.9"),
            ("c3d_gait", "Gait.c3d", "", ""), ("camargo_treadmill", "treadmill_01_01_grf.mot", "74.8", "0.95")]
    lines = ["# a study of the shared recordings", "trial,subject,mass_kg,leg_m,speed_m_s,condition,aliases"]
    lines += [f"{shared_data(a, b)},S{i},{m},{leg},{'1.2' if i == 3 else ''},normal,{'RASI=R.ASIS' if i else ''}"
              for i, (a, b, m, leg) in enumerate(rows)]
    return ("\n".join(lines) + "\n").encode()


def _both(reader: Callable[[Path], object]) -> Callable[[Path], None]:
    """The format's reader, then :func:`read_trial` (detection, pairing, lab frame) on the same file; raises the
    last package error when neither read it."""

    def run(path: Path) -> None:
        error = None
        for call in (reader, read_trial):
            try:
                call(path)
            except GaitModelsError as exc:
                error = exc
        if error is not None:
            raise error

    return run


def _c3d(path: Path) -> None:
    """:func:`read_c3d`, then :func:`read_trial` (the lab frame) only on a file it read: each ezc3d read of a
    spinning mutant costs one wall-clock limit, and an input is one read."""
    read_c3d(path)
    read_trial(path)


def _subjects(path: Path) -> None:
    read_subjects_table(path)
    read_subjects_speeds(path)


def _manifest(path: Path) -> None:
    load_definition(path, analyses=("cycles", "rollfactor")).tasks()


def _tab_run_trc_seed() -> bytes:
    """addbio walking1.trc with the header fields written as Cortex/EVaRT do (runs of tabs and spaces between
    them) and declaring fewer markers than it names (issue 11)."""
    lines = shared_data("addbio_subject4", "walking1.trc").read_bytes().split(b"\n")
    lines[1] = b"\t\t".join(lines[1].split(b"\t"))
    values = lines[2].split(b"\t")
    values[3] = b"40"  # NumMarkers: fewer than the 51 named
    lines[2] = b"\t\t".join(b"  " + v for v in values)
    return b"\n".join(lines)


#: reader → (seed file, file name of the mutant, what to call, CI inputs)
TARGETS: dict[str, tuple[Callable[[], bytes], str, Callable[[Path], None], int]] = {
    "trc": (lambda: shared_data("addbio_subject4", "walking1.trc").read_bytes(), "m.trc", _both(read_trc), 60),
    "trc_tab_runs": (_tab_run_trc_seed, "m.trc", _both(read_trc), 30),
    "mot": (lambda: shared_data("addbio_subject4", "walking1_grf.mot").read_bytes(), "m_grf.mot", _both(read_mot),
            80),
    "forces": (lambda: shared_data("bmc_walk", "walk2.forces").read_bytes(), "m.forces", _both(read_forces), 50),
    "c3d": (lambda: shared_data("c3d_gait", "Gait.c3d").read_bytes(), "m.c3d", _c3d, 15),
    "wbds_mkr": (lambda: shared_data("wbds_format", "WBDS01walkT05mkr_head.txt").read_bytes(),
                 "WBDS01walkT05mkr.txt", _both(read_wbds_markers), 80),
    "wbds_grf": (lambda: shared_data("wbds_format", "WBDS01walkT05grf_head.txt").read_bytes(),
                 "WBDS01walkT05grf.txt", _both(read_wbds_forces), 80),
    "csv": (lambda: shared_data("gatk_vgrf", "example_vertical_grf.csv").read_bytes(), "m.csv",
            _both(read_vgrf_csv), 60),
    "subjects": (lambda: shared_data("wbds_format", "wbds_young_subjects.csv").read_bytes(), "subjects.csv",
                 _subjects, 80),
    "manifest": (_manifest_seed, "manifest.csv", _manifest, 80),
}


class _TooSlow(Exception):
    pass


def _alarm(*_: object) -> None:
    raise _TooSlow


def fuzz(name: str, n: int, folder: Path) -> dict:
    """Run ``n`` mutants through the reader ``name``; the figures of the run."""
    make_seed, file_name, call, _ = TARGETS[name]
    seed = make_seed()
    call(_write(folder / file_name, seed))  # the seed itself reads
    keep = Path(os.environ["GAITMODELS_FUZZ_KEEP"]) if os.environ.get("GAITMODELS_FUZZ_KEEP") else None
    rng = random.Random(f"gaitmodels-fuzz-{name}")
    outside: list[dict] = []
    slowest, slow, read_ok = 0.0, 0, 0
    previous = signal.signal(signal.SIGALRM, _alarm)
    try:
        for i in range(n):
            data = mutate(seed, rng)
            path = _write(folder / file_name, data)
            t0 = time.perf_counter()
            signal.setitimer(signal.ITIMER_REAL, TIME_LIMIT_S)
            try:
                call(path)
                read_ok += 1
            except GaitModelsError:
                pass
            except _TooSlow:
                slow += 1
            except Exception as exc:  # noqa: BLE001 - exactly what the fuzz looks for
                where = traceback.extract_tb(exc.__traceback__)[-1]
                outside.append({"input": i, "type": type(exc).__name__, "message": str(exc)[:200],
                                "at": f"{Path(where.filename).name}:{where.lineno}"})
                if keep is not None:
                    keep.mkdir(parents=True, exist_ok=True)
                    (keep / f"{name}_{i}_{file_name}").write_bytes(data)
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            slowest = max(slowest, time.perf_counter() - t0)
    finally:
        signal.signal(signal.SIGALRM, previous)
    return {"reader": name, "inputs": n, "read": read_ok, "outside_family": outside, "over_10_s": slow,
            "max_s_per_input": round(slowest, 3),
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "peak_child_rss_mb": round(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024, 1)}


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


_RESULTS: list[dict] = []


@pytest.mark.parametrize("name", list(TARGETS))
def test_fuzz_every_reader_raises_only_package_errors_in_time(name, tmp_path):
    result = fuzz(name, N or TARGETS[name][3], tmp_path)
    _RESULTS.append(result)
    if LONG:
        print(f"\n{json.dumps(result)}")
        if os.environ.get("GAITMODELS_FUZZ_REPORT"):
            Path(os.environ["GAITMODELS_FUZZ_REPORT"]).write_text(json.dumps(_RESULTS, indent=1))
    assert result["outside_family"] == [] and result["over_10_s"] == 0, result
    assert result["max_s_per_input"] < TIME_LIMIT_S


def test_the_mutator_changes_its_seed_and_is_deterministic():
    seed = shared_data("wbds_format", "WBDS01walkT05grf_head.txt").read_bytes()
    a = [mutate(seed, random.Random(7)) for _ in range(50)]
    b = [mutate(seed, random.Random(7)) for _ in range(50)]
    assert a == b and sum(m != seed for m in a) >= 45  # reproducible, and (nearly) always a change
