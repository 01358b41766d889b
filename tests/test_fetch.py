"""Tests of gaitmodels.io.fetch and ``gaitmodels data fetch`` against a local figshare-like HTTP server.

The server (threading http.server on 127.0.0.1, ephemeral port) serves ``/articles/5722711`` (figshare v2 article
JSON) and ``/files/NAME`` with HTTP Range support; it can drop the connection mid-way or ignore Range. The fixture
files are tiny synthetic WBDS-like texts made here, never real data.
"""

from __future__ import annotations

import hashlib
import io
import json
import socket
import tarfile
import threading
import time
import urllib.parse
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest
from rich.console import Console

from gaitmodels.cli import main
from gaitmodels.errors import DownloadError, InvalidParameterError
from gaitmodels.io import fetch as F

ARTICLE = F.DATASETS["fukuchi"].article_id
MKR = "Time\tR.ASISX\tR.ASISY\tR.ASISZ\n0\t2400.98\t956.231\t1350.77\n0.007\tNaN\tNaN\tNaN\n"
GRF = "Time\tFx1\tFy1\tFz1\n1\t-0\t-0\t-0\n2\t-34.1\t557.56\t-25.79\n"
INFO = "FileName,Subject,Mass,Height,LegLength,GaitSpeed(m/s)\nWBDS01walkT05mkr.txt,1,74.3,181,0.89,1.21\n"


def _zip(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


def _ascii_zip() -> bytes:
    # WBDS layout: one top folder with WBDSxxwalkTyy{mkr,grf}.txt; padded so the transfer spans several reads.
    return _zip({
        "WBDSascii/WBDS01walkT05mkr.txt": MKR.encode() * 4000,
        "WBDSascii/WBDS01walkT05grf.txt": GRF.encode() * 4000,
        "WBDSascii/WBDS02walkT01mkr.txt": MKR.encode(),
        "WBDSascii/WBDS02walkT01grf.txt": GRF.encode(),
    })


@dataclass
class Server:
    base: str
    files: dict[str, bytes]
    md5_override: dict[str, str] = field(default_factory=dict)
    drop_first: set[str] = field(default_factory=set)
    """Files whose first GET sends all headers but only half the body, then closes the connection."""
    ignore_range: bool = False
    stall_s: float = 0.0
    """Seconds to wait after the headers of a file response before sending the body."""
    trickle_s: float = 0.0
    """Seconds between the single bytes of a file body (a server sending 1 byte every ``trickle_s``)."""
    redirect_to: str | None = None
    """Answer every file GET with a 302 to this URL."""
    trickle_headers_s: float = 0.0
    """Seconds between the single bytes of the status line and headers of every response (they never end)."""
    log: list[tuple[str, str | None]] = field(default_factory=list)

    def article(self) -> dict:
        return {
            "id": ARTICLE,
            "doi": "10.6084/m9.figshare.5722711",
            "files": [
                {
                    "id": i, "name": name, "size": len(data), "is_link_only": False,
                    "download_url": f"{self.base}/files/{name}",
                    "supplied_md5": "", "mimetype": "",
                    "computed_md5": self.md5_override.get(name, hashlib.md5(data).hexdigest()),
                }
                for i, (name, data) in enumerate(self.files.items())
            ],
        }

    def file_gets(self) -> list[tuple[str, str | None]]:
        return [(p, r) for p, r in self.log if p.startswith("/files/")]


def _handler(state: Server) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def log_message(self, *args: object) -> None:
            pass

        def _send(self, code: int, body: bytes, headers: dict[str, str] | None = None, cut: bool = False) -> None:
            if state.trickle_headers_s:  # a valid status line, then header lines one byte at a time, for ever
                try:
                    for byte in f"HTTP/1.1 {code} OK\r\n".encode() + b"X-Pad: " + b"x" * 10**6:
                        self.wfile.write(bytes([byte]))
                        self.wfile.flush()
                        time.sleep(state.trickle_headers_s)
                except OSError:  # the client gave up
                    return
            self.send_response(code)
            self.send_header("Content-Length", str(len(body)))
            for k, v in (headers or {}).items():
                self.send_header(k, v)
            self.end_headers()
            self.wfile.flush()
            if code != 404 and self.path.startswith("/files/") and state.stall_s:
                time.sleep(state.stall_s)
            if code != 404 and self.path.startswith("/files/") and state.trickle_s:
                for i in range(len(body)):
                    self.wfile.write(body[i : i + 1])
                    self.wfile.flush()
                    time.sleep(state.trickle_s)
                return
            self.wfile.write(body[: len(body) // 2] if cut else body)
            self.wfile.flush()
            if cut:
                self.close_connection = True
                self.connection.shutdown(socket.SHUT_RDWR)

        def do_GET(self) -> None:  # noqa: N802
            rng = self.headers.get("Range")
            state.log.append((self.path, rng))
            if self.path == f"/articles/{ARTICLE}":
                return self._send(200, json.dumps(state.article()).encode(), {"Content-Type": "application/json"})
            if state.redirect_to and self.path.startswith("/files/"):
                return self._send(302, b"", {"Location": state.redirect_to})
            name = urllib.parse.unquote(self.path.removeprefix("/files/"))
            if name not in state.files:
                return self._send(404, b"not found")
            data = state.files[name]
            cut = name in state.drop_first
            state.drop_first.discard(name)
            if rng and not state.ignore_range:
                start = int(rng.removeprefix("bytes=").split("-")[0])
                if start >= len(data):
                    return self._send(416, b"", {"Content-Range": f"bytes */{len(data)}"})
                return self._send(
                    206, data[start:], {"Content-Range": f"bytes {start}-{len(data) - 1}/{len(data)}"}, cut
                )
            return self._send(200, data, cut=cut)

    return Handler


@pytest.fixture
def server() -> Iterator[Server]:
    state = Server(base="", files={"WBDSinfo.csv": INFO.encode(), "WBDSascii.zip": _ascii_zip()})
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), _handler(state))
    httpd.daemon_threads = True
    state.base = f"http://127.0.0.1:{httpd.server_address[1]}"
    thread = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)
    thread.start()
    yield state
    httpd.shutdown()
    httpd.server_close()


def _fetch(server: Server, out: Path, **kw: object) -> F.FetchSummary:
    return F.fetch("fukuchi", out, api=server.base, timeout_s=5, show_progress=False, **kw)


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --- full fetch, resume, checksums ----------------------------------------------------------------------------


def test_full_fetch_downloads_verifies_and_extracts(server: Server, tmp_path: Path) -> None:
    buf = io.StringIO()
    s = F.fetch("fukuchi", tmp_path, api=server.base + "/", timeout_s=5, console=Console(file=buf, width=120))
    assert [f.status for f in s.files] == ["downloaded", "downloaded"]
    for name, data in server.files.items():
        assert (tmp_path / name).read_bytes() == data
        assert not (tmp_path / f"{name}.part").exists()
    assert s.bytes_transferred == sum(len(d) for d in server.files.values())
    assert all(f.md5_verified for f in s.files)
    ext = s.files[1].extracted
    assert ext is not None and ext.directory == tmp_path and (ext.n_members, ext.n_written) == (4, 4)
    assert (tmp_path / "WBDSascii" / "WBDS01walkT05grf.txt").read_text() == GRF * 4000
    assert s.subject_info == (tmp_path / "WBDSinfo.csv",)
    assert (s.n_marker_files, s.n_force_files) == (2, 2)
    assert s.example_trial == tmp_path / "WBDSascii" / "WBDS01walkT05mkr.txt"
    assert s.cycles_command == f"gaitmodels cycles {s.example_trial} --subjects {tmp_path / 'WBDSinfo.csv'}"
    assert s.study_command == (f"gaitmodels study run {tmp_path / 'WBDSascii'} --subjects "
                               f"{tmp_path / 'WBDSinfo.csv'} --db wbds.sqlite")
    assert "WBDSascii.zip" in buf.getvalue()  # the progress bar names the file
    # the study finds the fetched subject information on its own too (one folder up)
    from gaitmodels.study import load_definition

    trials = {t.trial_id: t for t in load_definition(tmp_path / "WBDSascii", analyses=("cycles",)).trials}
    assert (trials["WBDS01walkT05"].mass_kg, trials["WBDS01walkT05"].speed_m_s) == (74.3, 1.21)
    assert trials["WBDS02walkT01"].problem is not None  # no row for subject 2 in this small table


def test_interrupted_transfer_resumes_in_the_same_run(server: Server, tmp_path: Path) -> None:
    size = len(server.files["WBDSascii.zip"])
    server.drop_first.add("WBDSascii.zip")
    s = _fetch(server, tmp_path, only=["*.zip"], extract=False)
    assert s.files[0].status == "downloaded"
    assert (tmp_path / "WBDSascii.zip").read_bytes() == server.files["WBDSascii.zip"]
    assert server.file_gets() == [("/files/WBDSascii.zip", None), ("/files/WBDSascii.zip", f"bytes={size // 2}-")]
    assert s.bytes_transferred == size  # half, then the other half: nothing fetched twice


def test_interrupted_transfer_resumes_on_rerun(server: Server, tmp_path: Path) -> None:
    size = len(server.files["WBDSascii.zip"])
    server.drop_first.add("WBDSascii.zip")
    with pytest.raises(DownloadError, match=r"WBDSascii\.zip.*interrupted.*rerun the same command to resume"):
        _fetch(server, tmp_path, only=["*.zip"], retries=0)
    part = tmp_path / "WBDSascii.zip.part"
    assert part.stat().st_size == size // 2 and not (tmp_path / "WBDSascii.zip").exists()
    s = _fetch(server, tmp_path, only=["*.zip"], retries=0)
    assert s.files[0].status == "resumed" and s.files[0].bytes_transferred == size - size // 2
    assert server.file_gets()[-1] == ("/files/WBDSascii.zip", f"bytes={size // 2}-")
    assert F.md5_of(tmp_path / "WBDSascii.zip") == hashlib.md5(server.files["WBDSascii.zip"]).hexdigest()
    assert not part.exists()


def test_server_ignoring_range_restarts_cleanly(server: Server, tmp_path: Path) -> None:
    server.ignore_range = True
    (tmp_path / "WBDSinfo.csv.part").write_bytes(b"garbage!")  # a stale partial file that is not even a prefix
    s = _fetch(server, tmp_path, only=["WBDSinfo*"])
    assert server.file_gets() == [("/files/WBDSinfo.csv", "bytes=8-")]
    assert (tmp_path / "WBDSinfo.csv").read_bytes() == INFO.encode()
    assert s.files[0].bytes_transferred == len(INFO)


def test_full_length_part_is_verified_without_refetching_the_body(server: Server, tmp_path: Path) -> None:
    (tmp_path / "WBDSinfo.csv.part").write_bytes(INFO.encode())  # 416 from the server: all bytes already here
    s = _fetch(server, tmp_path, only=["wbdsINFO.*"])
    assert s.files[0].status == "resumed" and s.files[0].bytes_transferred == 0
    assert (tmp_path / "WBDSinfo.csv").read_bytes() == INFO.encode()


def test_md5_mismatch_names_file_expected_and_got(server: Server, tmp_path: Path) -> None:
    server.md5_override["WBDSinfo.csv"] = "0" * 32
    got = hashlib.md5(INFO.encode()).hexdigest()
    with pytest.raises(DownloadError) as exc:
        _fetch(server, tmp_path, only=["WBDSinfo.csv"])
    msg = str(exc.value)
    assert "WBDSinfo.csv" in msg and "0" * 32 in msg and got in msg and "Rerun" in msg
    assert not (tmp_path / "WBDSinfo.csv").exists() and not (tmp_path / "WBDSinfo.csv.part").exists()


def test_server_sending_more_than_the_stated_size_is_refused(server: Server, tmp_path: Path) -> None:
    rf = F.RemoteFile("WBDSinfo.csv", len(INFO) - 5, f"{server.base}/files/WBDSinfo.csv", None)
    with pytest.raises(DownloadError, match=rf"WBDSinfo\.csv.*more than the {len(INFO) - 5} bytes"):
        F.download_file(rf, tmp_path, timeout_s=5)
    assert list(tmp_path.iterdir()) == []


def test_rerun_downloads_and_writes_nothing(server: Server, tmp_path: Path) -> None:
    _fetch(server, tmp_path)
    n_before = len(server.file_gets())
    member = tmp_path / "WBDSascii" / "WBDS02walkT01mkr.txt"
    mtime = member.stat().st_mtime_ns
    s = _fetch(server, tmp_path)
    assert len(server.file_gets()) == n_before == 2
    assert [f.status for f in s.files] == ["skipped", "skipped"] and s.bytes_transferred == 0
    assert s.files[1].extracted is not None and s.files[1].extracted.n_written == 0
    assert member.stat().st_mtime_ns == mtime
    member.write_text("damaged")  # a damaged member is restored, the others stay untouched
    s = _fetch(server, tmp_path)
    assert s.files[1].extracted.n_written == 1 and member.read_text() == MKR


def test_corrupted_local_file_is_downloaded_again(server: Server, tmp_path: Path) -> None:
    _fetch(server, tmp_path, only=["WBDSinfo.csv"])
    (tmp_path / "WBDSinfo.csv").write_bytes(INFO.encode().upper())  # same size, wrong MD5
    s = _fetch(server, tmp_path, only=["WBDSinfo.csv"])
    assert s.files[0].status == "downloaded" and (tmp_path / "WBDSinfo.csv").read_bytes() == INFO.encode()


def test_only_and_no_extract(server: Server, tmp_path: Path) -> None:
    s = _fetch(server, tmp_path, only=["WBDSinfo*", "*ascii.zip"], extract=False)
    assert [f.name for f in s.files] == ["WBDSinfo.csv", "WBDSascii.zip"]
    assert s.files[1].extracted is None and not (tmp_path / "WBDSascii").exists()
    assert s.n_marker_files == 0 and s.example_trial is None and s.cycles_command is None
    with pytest.raises(InvalidParameterError, match=r"'\*c3d\*' matches no file.*WBDSinfo\.csv, WBDSascii\.zip"):
        _fetch(server, tmp_path, only=["*c3d*"])


# --- metadata and network errors --------------------------------------------------------------------------------


def test_offline_gives_clear_error_fast(tmp_path: Path) -> None:
    with pytest.raises(DownloadError, match=r"no connection.*rerun the same command"):
        F.fetch("fukuchi", tmp_path, api=f"http://127.0.0.1:{_closed_port()}", timeout_s=2, show_progress=False)


def test_connection_lost_before_any_byte_is_an_offline_error(tmp_path: Path) -> None:
    rf = F.RemoteFile("x.bin", 10, f"http://127.0.0.1:{_closed_port()}/files/x.bin", None)
    with pytest.raises(DownloadError, match=r"x\.bin.*no connection"):
        F.download_file(rf, tmp_path, timeout_s=2)


def test_stalled_server_times_out_with_clear_error(server: Server, tmp_path: Path) -> None:
    server.stall_s = 1.0
    with pytest.raises(DownloadError, match=r"WBDSinfo\.csv.*timed out.*rerun the same command"):
        F.fetch("fukuchi", tmp_path, api=server.base, only=["WBDSinfo*"], timeout_s=0.2, show_progress=False)


def test_api_from_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(F.API_ENV_VAR, "http://mirror.example/v2/")
    assert F.resolve_api() == "http://mirror.example/v2"
    assert F.resolve_api("http://other/v2") == "http://other/v2"
    monkeypatch.delenv(F.API_ENV_VAR)
    assert F.resolve_api() == F.DEFAULT_API


@pytest.mark.parametrize("name", ["../evil.txt", "sub/x.txt", "", ".."])
def test_unsafe_remote_file_name_refused(server: Server, tmp_path: Path, name: str) -> None:
    server.files = {name: b"x"}
    with pytest.raises(DownloadError, match="not a plain file name"):
        _fetch(server, tmp_path / "out")
    assert not (tmp_path / "out").exists() and not (tmp_path / "evil.txt").exists()


def test_non_figshare_json_refused(server: Server, tmp_path: Path) -> None:
    server.article = lambda: {"items": []}  # type: ignore[method-assign]
    with pytest.raises(DownloadError, match="not a figshare article document"):
        _fetch(server, tmp_path)


# --- archives ---------------------------------------------------------------------------------------------------


def _symlink_zip() -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("WBDSascii/WBDS01walkT05mkr.txt", MKR)
        link = zipfile.ZipInfo("WBDSascii/link")
        link.external_attr = (0o120777 << 16)
        zf.writestr(link, "/etc/passwd")
    return buf.getvalue()


def _tar(add: list[tuple[str, bytes | None, bytes]]) -> bytes:
    """A tar.gz of (name, data, type) members; for link types data is the link target."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tf:
        for name, data, kind in add:
            info = tarfile.TarInfo(name)
            info.type = kind
            if kind == tarfile.REGTYPE:
                info.size = len(data or b"")
                tf.addfile(info, io.BytesIO(data or b""))
            else:
                info.linkname = (data or b"").decode()
                tf.addfile(info)
    return buf.getvalue()


UNSAFE = {
    "zip-dotdot": ("x.zip", lambda: _zip({"WBDSascii/ok.txt": b"ok", "WBDSascii/../../evil.txt": b"x"})),
    "zip-absolute": ("x.zip", lambda: _zip({"ok.txt": b"ok", "/tmp/evil.txt": b"x"})),
    "zip-drive": ("x.zip", lambda: _zip({"ok.txt": b"ok", "C:\\evil.txt": b"x"})),
    "zip-backslash": ("x.zip", lambda: _zip({"ok.txt": b"ok", "a\\..\\..\\evil.txt": b"x"})),
    "zip-symlink": ("x.zip", _symlink_zip),
    "tar-symlink": ("x.tar.gz", lambda: _tar([("ok.txt", b"ok", tarfile.REGTYPE), ("l", b"/etc", tarfile.SYMTYPE)])),
    "tar-hardlink": ("x.tgz", lambda: _tar([("ok.txt", b"ok", tarfile.REGTYPE), ("h", b"/etc/x", tarfile.LNKTYPE)])),
    "tar-dotdot": ("x.tar", lambda: _tar([("ok.txt", b"ok", tarfile.REGTYPE), ("../evil", b"x", tarfile.REGTYPE)])),
}


@pytest.mark.parametrize("case", sorted(UNSAFE))
def test_unsafe_archive_refused_and_nothing_extracted(tmp_path: Path, case: str) -> None:
    name, make = UNSAFE[case]
    archive = tmp_path / name
    archive.write_bytes(make())
    dest = tmp_path / "dest"
    dest.mkdir()
    with pytest.raises(DownloadError, match=r"(?i)nothing was extracted"):
        F.safe_extract(archive, dest)
    assert list(dest.rglob("*")) == [] and not (tmp_path / "evil.txt").exists()


def test_zip_slip_through_fetch(server: Server, tmp_path: Path) -> None:
    server.files["WBDSascii.zip"] = _zip({"WBDSascii/WBDS01walkT05mkr.txt": b"x", "../escape.txt": b"x"})
    out = tmp_path / "out"
    with pytest.raises(DownloadError, match=r"WBDSascii\.zip.*'\.\./escape\.txt'.*outside"):
        _fetch(server, out)
    assert not (tmp_path / "escape.txt").exists() and not (out / "WBDSascii").exists()
    assert (out / "WBDSascii.zip").exists()  # the verified download stays; only extraction was refused


def test_tar_and_loose_archive_extract_into_named_folder(tmp_path: Path) -> None:
    archive = tmp_path / "WBDSextra.tar.gz"
    archive.write_bytes(_tar([("a.txt", b"alpha", tarfile.REGTYPE), ("sub/b.txt", b"beta", tarfile.REGTYPE)]))
    res = F.safe_extract(archive, tmp_path)
    assert res.directory == tmp_path / "WBDSextra" and (res.n_members, res.n_written) == (2, 2)
    assert (tmp_path / "WBDSextra" / "sub" / "b.txt").read_bytes() == b"beta"
    assert F.safe_extract(archive, tmp_path).n_written == 0


def test_corrupt_archive_is_a_download_error(tmp_path: Path) -> None:
    archive = tmp_path / "bad.zip"
    archive.write_bytes(_ascii_zip()[:-60])  # truncated central directory
    with pytest.raises(DownloadError, match=r"bad\.zip.*not a zip or tar archive|bad\.zip.*corrupt"):
        F.safe_extract(archive, tmp_path)


# --- CLI --------------------------------------------------------------------------------------------------------


def test_cli_json_summary_with_env_api(
    server: Server, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(F.API_ENV_VAR, server.base)
    code = main(["data", "fetch", "fukuchi", str(tmp_path), "--only", "WBDSinfo*", "--only", "*.zip", "--json"])
    out = capsys.readouterr().out
    assert code == 0
    doc = json.loads(out)
    assert doc["dataset"] == "fukuchi" and doc["doi"] == "10.6084/m9.figshare.5722711"
    assert doc["api"] == server.base
    assert [f["status"] for f in doc["files"]] == ["downloaded", "downloaded"]
    assert doc["bytes_transferred"] == sum(len(d) for d in server.files.values())
    assert doc["subject_info"] == [str(tmp_path / "WBDSinfo.csv")]
    assert doc["n_marker_files"] == 2 and doc["files"][1]["extracted"]["n_written"] == 4
    assert "gaitmodels cycles" in doc["cycles_command"]


def test_cli_text_summary(server: Server, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "fetch", "fukuchi", str(tmp_path), "--api", server.base]) == 0
    out = capsys.readouterr().out
    assert "2 downloaded" in out and "Subject information:" in out and "gaitmodels cycles" in out
    assert f"gaitmodels study run {tmp_path / 'WBDSascii'} --subjects {tmp_path / 'WBDSinfo.csv'}" in out.replace(
        "\n", "")


def test_cli_offline_exits_2_with_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["data", "fetch", "fukuchi", str(tmp_path), "--api", f"http://127.0.0.1:{_closed_port()}",
                 "--timeout", "2"])
    err = capsys.readouterr().err
    assert code == 2 and "no connection" in err and "Traceback" not in err


def test_cli_unknown_dataset(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "fetch", "camargo", str(tmp_path / "x")]) == 2
    assert "known data sets: fukuchi" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_crc_error_in_member_is_a_download_error_and_leaves_no_temp_file(tmp_path: Path) -> None:
    archive = tmp_path / "crc.zip"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as zf:
        zf.writestr("WBDSascii/b.txt", bytes(range(256)) * 8)
    raw = bytearray(buf.getvalue())
    raw[raw.index(bytes(range(256))) + 100] ^= 0xFF  # corrupt the stored payload: CRC-32 check fails
    archive.write_bytes(bytes(raw))
    with pytest.raises(DownloadError, match=r"crc\.zip: corrupt archive.*rerun"):
        F.safe_extract(archive, tmp_path)
    assert not list(tmp_path.rglob("*.extracting")) and not (tmp_path / "WBDSascii" / "b.txt").exists()


# --- hostile servers and archives (issue 12) -------------------------------------------------------------------


def test_file_and_ftp_urls_are_refused_and_nothing_is_copied(server: Server, tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text("local data")
    server.article = lambda: {"files": [{"name": "WBDSinfo.csv", "size": 10, "download_url": secret.as_uri(),
                                         "computed_md5": ""}]}  # type: ignore[method-assign]
    with pytest.raises(DownloadError, match=r"download URL of 'WBDSinfo\.csv' 'file:///.*' is not an http\(s\) URL"):
        _fetch(server, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    with pytest.raises(DownloadError, match=r"figshare API base 'file:///tmp' is not an http\(s\) URL.*--api"):
        F.fetch("fukuchi", tmp_path / "out", api="file:///tmp", show_progress=False)
    # a redirect may not leave http(s) either (urllib itself follows one to ftp://)
    server.article = lambda: Server.article(server)  # type: ignore[method-assign]
    server.redirect_to = "ftp://127.0.0.1/WBDSinfo.csv"
    with pytest.raises(DownloadError, match=r"redirect from .*/files/WBDSinfo\.csv to 'ftp://127.*' is not an http"):
        _fetch(server, tmp_path / "out", only=["WBDSinfo*"])
    assert not (tmp_path / "out" / "WBDSinfo.csv").exists()


def test_metadata_over_the_cap_is_refused_unread(server: Server, tmp_path: Path) -> None:
    pad = " " * (F.MAX_METADATA_BYTES + 1)
    server.article = lambda: json.loads("{}") | {"files": [], "pad": pad}  # type: ignore[method-assign]
    t0 = time.perf_counter()
    with pytest.raises(DownloadError, match=r"article metadata is larger than 16 MB"):
        _fetch(server, tmp_path)
    assert time.perf_counter() - t0 < 5


def test_a_server_sending_one_byte_at_a_time_meets_the_total_time_limit(server: Server, tmp_path: Path,
                                                                        capsys: pytest.CaptureFixture[str]) -> None:
    server.trickle_s = 0.02  # each read arrives well inside the 5 s socket timeout: only the total limit stops it
    t0 = time.perf_counter()
    code = main(["data", "fetch", "fukuchi", str(tmp_path), "--api", server.base, "--only", "WBDSinfo*",
                 "--max-time", "0.5", "--json"])
    err = capsys.readouterr().err
    assert code == 2 and "WBDSinfo.csv: download from" in err and "longer than its 0.5 s limit" in err
    assert "--max-time" in err and time.perf_counter() - t0 < 3
    part = tmp_path / "WBDSinfo.csv.part"
    assert 0 < part.stat().st_size < len(INFO)  # kept for the resume
    server.trickle_s = 0.0
    assert _fetch(server, tmp_path, only=["WBDSinfo*"]).files[0].status == "resumed"
    assert (tmp_path / "WBDSinfo.csv").read_text() == INFO
    for bad in ("nan", "0", "-1", "inf"):
        assert main(["data", "fetch", "fukuchi", str(tmp_path), "--api", server.base, "--max-time", bad]) == 2
        assert "--max-time must be a finite number of seconds > 0" in capsys.readouterr().err


def test_a_server_trickling_its_headers_meets_the_total_time_limit(server: Server, tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """The status line and headers a byte every 20 ms: each read is inside the 5 s socket timeout and the headers
    never end, so only the total limit can stop the fetch (before: it hung until the server gave up)."""
    server.trickle_headers_s = 0.02
    t0 = time.perf_counter()
    code = main(["data", "fetch", "fukuchi", str(tmp_path), "--api", server.base, "--max-time", "0.5", "--json"])
    err = capsys.readouterr().err
    assert code == 2 and "(article metadata): the fetch took longer than its 0.5 s limit" in err, err
    assert time.perf_counter() - t0 < 3 and not any(tmp_path.iterdir())


@pytest.mark.parametrize(("size", "why"), [(-5, "not a whole number of bytes from 0"), (12.5, "not a whole"),
                                           (1e400, "not a whole"), (2**62, "not a whole number of bytes from 0"),
                                           ("many", "not a whole"), (None, "not a number of bytes"),
                                           (True, "not a number of bytes")])
def test_article_sizes_that_are_not_byte_counts_are_refused(server: Server, tmp_path: Path, size: object,
                                                            why: str) -> None:
    doc = Server.article(server)
    doc["files"][0]["size"] = size
    body = json.dumps(doc).replace("Infinity", "1e400")
    server.article = lambda: json.loads(body.replace("1e400", "1" + "0" * 400)) if size == 1e400 else json.loads(
        body)  # type: ignore[method-assign]
    with pytest.raises(DownloadError, match=rf"file 'WBDSinfo\.csv' has size .* {why}"):
        _fetch(server, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_non_ascii_file_name_downloads_under_its_name(server: Server, tmp_path: Path) -> None:
    name = "WBDSinfo_Müller_señal_測定.csv"
    server.files = {name: INFO.encode()}
    s = _fetch(server, tmp_path)
    assert [f.status for f in s.files] == ["downloaded"] and (tmp_path / name).read_text() == INFO
    assert s.subject_info == (tmp_path / name,)
    assert server.file_gets()[0][0] == "/files/" + urllib.parse.quote(name)  # sent percent-encoded


@pytest.mark.parametrize("name", ["WBDS\nrm -rf ~.csv", "a\x1b[31mred.csv", "x" * 256 + ".csv", "\u202egpj.csv"])
def test_names_that_cannot_be_written_safely_are_refused(server: Server, tmp_path: Path, name: str) -> None:
    server.files = {name: b"x"}
    why = r"(control or invisible formatting characters|longer than 255 bytes)"
    with pytest.raises(DownloadError, match=why + "; refusing"):
        _fetch(server, tmp_path / "out")
    archive = tmp_path / "names.zip"
    archive.write_bytes(_zip({"ok.txt": b"ok", f"WBDSascii/{name}": b"x"}))
    (tmp_path / "dest").mkdir()
    with pytest.raises(DownloadError, match=r"cannot be written safely; nothing was extracted"):
        F.safe_extract(archive, tmp_path / "dest")
    assert list((tmp_path / "dest").iterdir()) == []


def test_a_zip_bomb_is_refused_before_a_byte_is_written(tmp_path: Path) -> None:
    archive = tmp_path / "WBDSascii.zip"
    archive.write_bytes(_zip({"WBDSascii/WBDS01walkT05mkr.txt": MKR.encode(),
                              "WBDSascii/zeros.txt": bytes(64 * 2**20)}))  # 64 MiB of zeros in ~64 KiB
    assert archive.stat().st_size < 200_000
    dest = tmp_path / "dest"
    dest.mkdir()
    with pytest.raises(DownloadError, match=r"'WBDSascii/zeros\.txt' unpacks 67,108,864 bytes from .*more than "
                                            r"200 : 1, a zip bomb.*nothing was extracted"):
        F.safe_extract(archive, dest)
    assert list(dest.rglob("*")) == []
    tgz = tmp_path / "bomb.tar.gz"
    tgz.write_bytes(_tar([("zeros.bin", bytes(8 * 2**20), tarfile.REGTYPE)]))
    with pytest.raises(DownloadError, match=r"bomb\.tar\.gz: unpacks 8,388,608 bytes .* an archive bomb"):
        F.safe_extract(tgz, dest)
    assert list(dest.rglob("*")) == []


def test_an_archive_larger_than_the_free_space_is_refused_on_a_real_small_disk(tmp_path: Path) -> None:
    """A 1 MiB tmpfs in a user + mount namespace (``unshare -Urm``, no root needed; skipped where unavailable)."""
    import os
    import shutil
    import subprocess
    import sys

    if shutil.which("unshare") is None or subprocess.run(["unshare", "-Urm", "true"], capture_output=True,
                                                         check=False).returncode != 0:
        pytest.skip("no unprivileged user + mount namespace: a small real disk cannot be made here")
    archive = tmp_path / "WBDSascii.zip"
    archive.write_bytes(_zip({"WBDSascii/WBDS01walkT05mkr.txt": os.urandom(3 * 2**20)}))  # incompressible
    disk = tmp_path / "disk"
    disk.mkdir()
    code = ("import sys; from pathlib import Path; from gaitmodels.io.fetch import safe_extract\n"
            "try:\n    safe_extract(Path(sys.argv[1]), Path(sys.argv[2]))\nexcept Exception as e:\n    print(e)\n"
            "print(sorted(p.name for p in Path(sys.argv[2]).rglob('*')))")
    r = subprocess.run(["unshare", "-Urm", "sh", "-c", f'mount -t tmpfs -o size=1m tmpfs {disk} && '
                        f'"$0" -c "$1" {archive} {disk}', sys.executable, code],
                       capture_output=True, text=True, timeout=60, check=False)
    message, listing = r.stdout.strip().splitlines()
    assert "extracting needs 3 MB (+64 MB to spare) but" in message and "MB free" in message
    assert "nothing was extracted" in message and listing == "[]"
