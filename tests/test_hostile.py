"""Hostile environments and inputs (issue 12): output folders and the study database on a full, read-only or
blocked disk; a FIFO, a device, a folder, a 1 GiB sparse file and a 10⁶-column table given as a recording.

Full and read-only file systems are REAL: a 160 KiB tmpfs and a read-only bind mount in a user + mount namespace
(``unshare -Urm``, no root needed where unprivileged namespaces are enabled; skipped where they are not). Nothing
is mocked: the CLI runs as a user runs it, and SQLite meets the kernel's ENOSPC / EROFS.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import resource
import shutil
import sqlite3
import subprocess
import sys
import time
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_data

from gaitmodels.cli import main
from gaitmodels.errors import DataFormatError
from gaitmodels.io import read_trial
from gaitmodels.study.synthetic_data import SYNTHETIC_SUBJECTS, write_synthetic_wbds

GM = [sys.executable, "-c", "import sys; from gaitmodels.cli import main; sys.exit(main(sys.argv[1:]))"]


@pytest.fixture(scope="module")
def wbds(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("wbds")
    write_synthetic_wbds(d, subjects=SYNTHETIC_SUBJECTS[:2], speeds={"T03": 1.0, "T05": 1.1})
    return d


@pytest.fixture(scope="module")
def study_db(wbds, tmp_path_factory) -> Path:
    db = tmp_path_factory.mktemp("db") / "s.sqlite"
    assert main(["study", "run", str(wbds), "--db", str(db), "--analyses", "cycles", "--workers", "0",
                 "--no-progress"]) == 0
    return db


_DRIVER = """
import contextlib, io, json, subprocess, sys
from gaitmodels.cli import main
results = []
for step in json.loads(sys.argv[1]):
    if isinstance(step, str):  # a shell step (mount, fill the disk, ...)
        r = subprocess.run(step, shell=True, capture_output=True, text=True)
        results.append({"rc": r.returncode, "out": r.stdout, "err": r.stderr})
        continue
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(step)
    results.append({"rc": rc, "out": out.getvalue(), "err": err.getvalue()})
print(json.dumps(results))
"""


def _in_namespace(steps: list) -> list[dict]:
    """Run CLI calls (argv lists) and shell steps (strings) in ONE Python process that is root of a new user +
    mount namespace (its mounts vanish with it); returns each step's exit status, stdout and stderr."""
    if shutil.which("unshare") is None or subprocess.run(["unshare", "-Urm", "true"], capture_output=True,
                                                         check=False).returncode != 0:
        pytest.skip("no unprivileged user + mount namespace (unshare -Urm): a full or read-only file system "
                    "cannot be made here without root")
    r = subprocess.run(["unshare", "-Urm", sys.executable, "-c", _DRIVER, json.dumps(steps)], capture_output=True,
                       text=True, timeout=300, check=False)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def _counts(db: Path) -> tuple[str, dict[str, int]]:
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return (con.execute("PRAGMA integrity_check").fetchone()[0],
                dict(con.execute("SELECT status, COUNT(*) FROM tasks GROUP BY status").fetchall()))
    finally:
        con.close()


def test_a_full_disk_stops_the_run_with_exit_2_and_keeps_every_result(wbds, tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    db = disk / "s.sqlite"
    run = ["study", "run", str(wbds), "--db", str(db), "--workers", "0", "--no-progress", "--analyses"]
    steps = _in_namespace([
        f"mount -t tmpfs -o size=8m tmpfs {disk}",
        [*run, "cycles"],
        f"dd if=/dev/zero of={disk}/filler bs=64k",  # ends with ENOSPC: the disk is full
        [*run, "cycles,stiffness"],
        ["study", "status", "--db", str(db), "--json"],
        f"rm {disk}/filler",
        [*run, "cycles,stiffness"],
        f"cp {db} {tmp_path}/final.sqlite",
    ])
    first, full, status, more = (steps[i] for i in (1, 3, 4, 6))
    assert first["rc"] == 0, first["err"]
    assert full["rc"] == 2 and "Traceback" not in full["err"]
    assert f"--db {db}: cannot" in full["err"] and "the disk is full" in full["err"]
    assert "every result written so far is kept" in full["err"]
    # the database survived the full disk: the finished tasks kept, none shown as running
    rep = json.loads(status["out"])
    assert status["rc"] == 0 and rep["counts"]["running"] == 0 and rep["counts"]["done"] >= 4
    # with space again the rerun finishes the rest and reruns none of the kept results
    assert more["rc"] == 0, more["err"]
    assert f"{rep['counts']['done']} already finished" in more["out"]
    check, counts = _counts(tmp_path / "final.sqlite")
    assert check == "ok" and counts == {"done": 8}


def test_a_read_only_disk_serves_status_report_and_export_and_refuses_writes(study_db, wbds, tmp_path):
    ro = study_db.parent
    before = hashlib.sha256(study_db.read_bytes()).hexdigest()
    steps = _in_namespace([
        f"mount --bind {ro} {ro} && mount -o remount,bind,ro {ro}",
        ["study", "status", "--db", str(study_db), "--json"],
        ["study", "export", "--db", str(study_db), "--out", str(tmp_path / "export")],
        ["study", "run", str(wbds), "--db", str(study_db), "--analyses", "cycles", "--workers", "0"],
        ["study", "run", str(wbds), "--db", str(ro / "new" / "s.sqlite"), "--workers", "0"],
        ["study", "report", "--db", str(study_db), "--out", str(ro / "report")],
        f"ls {ro}",
    ])
    mount, status, _, run, new, report, listing = steps
    assert mount["rc"] == 0 and [s["rc"] for s in steps[1:6]] == [0, 0, 2, 2, 2]
    assert json.loads(status["out"])["counts"]["done"] == 4  # opened read-only
    assert len(list((tmp_path / "export").glob("*.parquet"))) == 4  # tasks, metrics, solver, trajectories
    assert f"--db {study_db}: cannot open the study database: the database or its folder is read-only" in run["err"]
    assert f"--db {ro / 'new' / 's.sqlite'}: cannot" in new["err"] and "file system is read-only" in new["err"]
    assert f"--out {ro / 'report'}: cannot" in report["err"] and "read-only" in report["err"]
    assert listing["out"].split() == [study_db.name, study_db.name + ".lock"]
    assert hashlib.sha256(study_db.read_bytes()).hexdigest() == before


def test_out_that_cannot_be_a_folder_fails_before_the_work_and_creates_nothing(study_db, tmp_path, capsys):
    rec = shared_data("addbio_subject4", "walking4.trc")
    a_file = tmp_path / "a_file"
    a_file.write_text("keep me")
    cases = [(a_file, "a file is in the way"), (a_file / "sub", "a part of the path is a file")]
    for out, cause in cases:
        for args in (["rollfactor", str(rec), "--mass", "62.6", "--out", str(out)],
                     ["study", "report", "--db", str(study_db), "--out", str(out)],
                     ["study", "export", "--db", str(study_db), "--out", str(out)]):
            t0 = time.perf_counter()
            assert main(args) == 2
            err = capsys.readouterr().err
            assert f"--out {out}: cannot write the output folder" in err and cause in err, err
            assert time.perf_counter() - t0 < 1.0  # refused when the options are parsed, before any reading
    assert a_file.read_text() == "keep me" and sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    # a place the kernel refuses (/proc: no such folder can be made, for root too): the OS error, explained
    assert main(["study", "export", "--db", str(study_db), "--out", "/proc/gaitmodels-out"]) == 2
    err = capsys.readouterr().err
    assert "/proc/gaitmodels-out: cannot" in err and "Traceback" not in err
    assert not Path("/proc/gaitmodels-out").exists()


def test_out_in_a_folder_without_write_permission(tmp_path, study_db, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        code = main(["study", "export", "--db", str(study_db), "--out", str(locked / "x")])
        err = capsys.readouterr().err
        if os.geteuid() == 0:  # root ignores permission bits: the folder is writable for it, and written
            assert code == 0 and (locked / "x" / "tasks.csv").is_file()
        else:
            assert code == 2 and f"--out {locked / 'x'}" in err and "permission denied" in err
    finally:
        locked.chmod(0o700)


@pytest.mark.parametrize("kind", ["fifo", "folder", "device"])
def test_a_fifo_a_folder_or_a_device_is_named_as_such(kind, tmp_path, capsys):
    path = {"fifo": tmp_path / "walk.trc", "folder": tmp_path / "walk_dir.trc", "device": Path("/dev/zero")}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    want = {"fifo": "is a FIFO (named pipe), not a regular file", "folder": "is a folder, not a file",
            "device": "is a character device (like /dev/zero), not a regular file"}[kind]
    if kind == "fifo":  # in a subprocess with a timeout: opening a FIFO would block for ever
        r = subprocess.run([*GM, "inspect", str(path)], capture_output=True, text=True, timeout=60, check=False)
        code, err = r.returncode, r.stderr
    else:
        code, err = main(["inspect", str(path)]), capsys.readouterr().err
    assert code == 2 and f"{path}: {want}" in err and "no such file" not in err
    with pytest.raises(DataFormatError, match=want.replace("(", r"\(").replace(")", r"\)")):
        read_trial(path)


def test_a_sparse_1_gib_file_is_refused_by_its_size_unread(tmp_path, monkeypatch):
    big = tmp_path / "walk.trc"
    with big.open("wb") as fh:
        fh.truncate(2**30)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    with pytest.raises(DataFormatError, match=r"walk\.trc: 1,024 MB, larger than the 512 MB limit .* "
                                              r"GAITMODELS_MAX_FILE_MB"):
        read_trial(big)
    assert time.perf_counter() - t0 < 1.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 50_000  # KiB: nothing was read
    # the limit is the user's: a real recording over a lowered limit is refused, under a raised one read
    real = shared_data("camargo_treadmill", "treadmill_01_01_grf.mot")
    monkeypatch.setenv("GAITMODELS_MAX_FILE_MB", "1")
    with pytest.raises(DataFormatError, match=r"larger than the 1 MB limit"):
        read_trial(real)
    monkeypatch.setenv("GAITMODELS_MAX_FILE_MB", "64")
    assert len(read_trial(real).plates) == 2


@pytest.mark.parametrize("fmt", ["trc", "mot", "subjects"])
def test_a_table_of_a_million_columns_fails_in_a_second(fmt, tmp_path, monkeypatch):
    n = 10**6
    row = "\t".join(["1.0"] * n)
    if fmt == "trc":
        text = ("PathFileType\t4\t(X/Y/Z)\tw.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
                f"100\t100\t3\t{n // 3}\tmm\nFrame#\tTime\t" + "M\t\t\t" * (n // 3) + "\n\n\n"
                + "\n".join(f"{i}\t{i / 100}\t{row}" for i in range(3)))
    elif fmt == "mot":
        text = ("w\nendheader\ntime\t" + "\t".join(f"f{i}_vx\tf{i}_vy\tf{i}_vz" for i in range(n // 3)) + "\n"
                + "\n".join(f"{i / 100}\t{row}" for i in range(3)))
    else:
        text = "subject," + ",".join(f"c{i}" for i in range(n)) + "\nS1," + ",".join(["1"] * n) + "\n"
    path = tmp_path / {"trc": "w.trc", "mot": "w_grf.mot", "subjects": "subjects.csv"}[fmt]
    path.write_text(text)
    t0 = time.perf_counter()
    from gaitmodels.io.wbds import read_subjects_table

    reader = read_subjects_table if fmt == "subjects" else read_trial
    with pytest.raises(DataFormatError, match=r"1,000,00\d columns in .* 20,000-column limit .* "
                                              "GAITMODELS_MAX_COLUMNS"):
        reader(path)
    assert time.perf_counter() - t0 < 3.0
    # the limit applies to real files too: lowered under the 19 columns of the Camargo .mot, it refuses it
    monkeypatch.setenv("GAITMODELS_MAX_COLUMNS", "10")
    with pytest.raises(DataFormatError, match=r"19 columns in .* 10-column limit"):
        read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"))


def test_a_limit_given_as_nonsense_is_refused_with_the_variable(monkeypatch):
    from gaitmodels.errors import InvalidParameterError

    for value in ("nan", "-3", "inf", "lots"):
        monkeypatch.setenv("GAITMODELS_MAX_COLUMNS", value)
        with pytest.raises(InvalidParameterError, match=rf"GAITMODELS_MAX_COLUMNS='{value}' must be a positive"):
            read_trial(shared_data("camargo_treadmill", "treadmill_01_01_grf.mot"))


@pytest.mark.parametrize("name", ["<script>alert(1)</script>.trc", "[x](javascript:alert(1)).trc",
                                  "![t](http://example.org/t.png)", "a*b*_c_ `code` &amp; |p| ~~s~~ \\n #1",
                                  "<img src=x onerror=alert(1)>", "walk\nsecond line.trc"])
def test_markdown_tables_show_file_names_as_written(name):
    import html as html_module

    import pandas as pd
    from markdown_it import MarkdownIt

    from gaitmodels.report.study_report import markdown_table

    md = markdown_table(pd.DataFrame({"trial": [name], "speed_m_s": [1.25]}), index=False)
    rendered = MarkdownIt("commonmark", {"html": True}).enable("table").render(md)
    cells = [html_module.unescape(c) for c in re.findall(r"<td>(.*?)</td>", rendered, flags=re.DOTALL)]
    # one row, the name shown exactly (line breaks folded), no tag, link or image made of it; the number unescaped
    assert cells == [name.replace("\n", " "), "1.25"]
    assert not any(tag in rendered for tag in ("<script", "<img", "<a ", "<em>", "<code>", "<del>", "<strong>"))


def _flipped_c3d(tmp_path: Path) -> Path:
    """c3d.org's Gait.c3d with ONE parameter byte changed (offset 4011: 2 → 15), which passes the structural checks
    and makes ezc3d allocate without bound (8 GB and more than 60 s before this cap)."""
    data = bytearray(shared_data("c3d_gait", "Gait.c3d").read_bytes())
    assert data[4011] == 2
    data[4011] = 15
    path = tmp_path / "flipped.c3d"
    path.write_bytes(data)
    return path


def test_a_corrupt_c3d_fails_in_seconds_under_the_memory_cap(tmp_path, monkeypatch):
    path = _flipped_c3d(tmp_path)
    monkeypatch.setenv("GAITMODELS_C3D_MEMORY_MB", "256")
    t0 = time.perf_counter()
    with pytest.raises(DataFormatError, match=r"flipped\.c3d: reading this C3D file needed more than 256 MB, so "
                                              r"its header or parameters are corrupt .* GAITMODELS_C3D_MEMORY_MB"):
        read_trial(path)
    assert time.perf_counter() - t0 < 10.0
    # the same cap reads the intact file (33 markers, 2 plates); the wall-clock limit is the user's too
    intact = read_trial(shared_data("c3d_gait", "Gait.c3d"))
    assert len(intact.markers.names) == 33 and len(intact.plates) == 2
    monkeypatch.setenv("GAITMODELS_C3D_MEMORY_MB", "100000")
    monkeypatch.setenv("GAITMODELS_C3D_TIMEOUT_S", "0.5")
    t0 = time.perf_counter()
    with pytest.raises(DataFormatError, match=r"did not finish reading within 0\.5 s.* GAITMODELS_C3D_TIMEOUT_S"):
        read_trial(path)
    assert time.perf_counter() - t0 < 5.0


def test_a_c3d_whose_analog_rate_is_zero_says_its_platforms_are_left_out(tmp_path):
    """Gait.c3d with its ANALOG:RATE parameter set to 0 (the fuzz long run's one finding was a division by a zero
    analog rate): the two declared platforms without samples are named in the notes, not dropped silently."""
    import warnings

    data = bytearray(shared_data("c3d_gait", "Gait.c3d").read_bytes())
    at = data.rfind(b"RATE", 0, data.find(b"Analog Sample Rate"))  # ANALOG:RATE: name, offset(2), type, dims
    assert data[at + 6] == 4 and data[at + 7] == 0  # a float scalar
    data[at + 8 : at + 12] = bytes(4)
    path = tmp_path / "zero_rate.c3d"
    path.write_bytes(data)
    from gaitmodels.errors import GaitModelsError
    from gaitmodels.io.c3d import read_c3d

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        raw = read_c3d(path)
        assert raw.plates == () and len(raw.markers.positions) == 33
        assert "force platform(s) 1, 2 declared in FORCE_PLATFORM but holding no analog samples (ANALOG rate 0 Hz)" \
            in raw.notes["c3d_empty_platforms"]
        # ezc3d lays the frames out by that rate: the markers come out garbled, and the lab frame says so
        with pytest.raises(GaitModelsError, match="zero_rate.c3d"):
            read_trial(path)


_RECORDINGS = [("camargo_treadmill/treadmill_01_01_grf.mot", ["--mass", "74.8", "--leg-length", "0.95"]),
               ("opensim_gait2354/subject01_walk1.trc", ["--mass", "72.6"]), ("bmc_walk/walk1.trc", []),
               ("bmc_walk/walk2.trc", ["--mass", "70"]), ("addbio_subject4/walking1.trc", ["--mass", "62.6"]),
               ("addbio_subject4/walking4.trc", ["--mass", "62.6"]), ("c3d_gait/Gait.c3d", ["--mass", "70"]),
               ("gatk_vgrf/example_vertical_grf.csv", ["--mass", "70"]),
               ("wbds_format/WBDS01walkT05mkr_head.txt", ["--mass", "70"])]


@pytest.mark.parametrize(("rel", "extra"), _RECORDINGS, ids=[r for r, _ in _RECORDINGS])
def test_no_numpy_runtime_warning_on_the_shared_recordings(rel, extra, capsys):
    """``python -W error::RuntimeWarning``: inspect and cycles on every shared recording end in a result or a
    clear error (exit 0 or 2), never a warning (an empty slice, 0/0) leaking to stderr."""
    import warnings

    rec = str(shared_data(*rel.split("/")))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        codes = [main(["inspect", rec, "--json", *extra]), main(["cycles", rec, "--json", *extra])]
    err = capsys.readouterr().err
    assert codes[0] == 0 and codes[1] in (0, 2) and "Warning" not in err and "Traceback" not in err


def test_pool_workers_die_with_a_killed_runner(wbds, tmp_path):
    """SIGKILL of `study run` (the runner alone, not its process group): no worker is alive 10 s later."""
    import psutil

    db = tmp_path / "killed.sqlite"
    proc = subprocess.Popen([*GM, "study", "run", str(wbds), "--db", str(db), "--workers", "2", "--analyses",
                             "fit-bslip-c", "--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runner = psutil.Process(proc.pid)
    deadline = time.monotonic() + 60
    workers: list = []
    while time.monotonic() < deadline and len(workers) < 2:  # the pool's workers (not the resource tracker)
        time.sleep(0.1)
        workers = [c for c in runner.children(recursive=True) if "resource_tracker" not in " ".join(c.cmdline())]
    time.sleep(1.0)  # the workers are now importing or fitting
    family = runner.children(recursive=True)
    assert len(workers) >= 2, "the pool did not start"
    proc.kill()
    proc.wait()
    _, alive = psutil.wait_procs(family, timeout=10)
    for p in alive:  # clean up before failing
        p.kill()
    assert alive == [], f"{len(alive)} of {len(family)} processes of the killed run still alive after 10 s"


def test_a_run_killed_mid_run_again_and_again_progresses_and_ends_with_the_uninterrupted_numbers(tmp_path):
    """The runner SIGKILLed as soon as a start has stored three more results (workers die with it, rebuilding their
    solvers each time), four times: every start stores results within 60 s (each task's result is sent as it is
    made, not with its trial's chunk), and the finished study has the numbers of a run never interrupted. Killing
    on progress rather than after a fixed time keeps the test meaningful on a loaded machine (a fixed 10 s stored
    nothing at load 10)."""
    from gaitmodels.study import StudyStore, load_definition, run_study

    analyses = "cycles,fit-bslip-c,fit-vpp-v"  # the cheapest and the costliest fit
    wbds = tmp_path / "wbds"  # 2 subjects × 6 speeds, 36 tasks: more than four starts store before their kills
    speeds = {f"T0{i}": 0.96 + 0.04 * i for i in range(1, 7)}
    write_synthetic_wbds(wbds, subjects=SYNTHETIC_SUBJECTS[:2], speeds=speeds)
    db = tmp_path / "killed.sqlite"

    def finished() -> int:
        try:
            return sum(n for s, n in _counts(db)[1].items() if s in ("done", "failed", "unprocessable"))
        except sqlite3.OperationalError:  # not created yet, or locked by the writer for a moment
            return -1

    total = 12 * len(analyses.split(","))
    counts: list[int] = []
    for _ in range(4):
        before = max(finished(), 0)
        proc = subprocess.Popen([*GM, "study", "run", str(wbds), "--db", str(db), "--workers", "2", "--analyses",
                                 analyses, "--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 60.0
        while proc.poll() is None and time.monotonic() < deadline and finished() < before + 3:
            time.sleep(0.1)
        if proc.poll() is None:
            proc.kill()  # the runner alone, as a scheduler's kill would
        proc.wait()
        counts.append(max(finished(), 0))
        if proc.returncode == 0 or counts[-1] == total:  # done (perhaps killed while closing its pool)
            break
    assert counts[0] > 0 and all(b > a for a, b in pairwise(counts)), counts
    assert counts[0] < total, "the first run must be killed in the middle"
    run_study(load_definition(wbds, analyses=tuple(analyses.split(","))), db, workers=2)
    reference = tmp_path / "reference.sqlite"  # a pool gives the serial numbers (test_study_execution)
    run_study(load_definition(wbds, analyses=tuple(analyses.split(","))), reference, workers=2)
    with StudyStore(db) as a, StudyStore(reference) as b:
        got = a.metrics_frame(wide=False).set_index(["key", "name"])["value"].sort_index()
        want = b.metrics_frame(wide=False).set_index(["key", "name"])["value"].sort_index()
    assert len(want) > 50 and got.index.equals(want.index)
    np.testing.assert_allclose(got.to_numpy(), want.to_numpy(), rtol=1e-9, atol=1e-12, equal_nan=True)
