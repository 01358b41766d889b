"""Download public walking data sets from figshare: ``gaitmodels data fetch fukuchi DIR``.

Data set: Fukuchi, Fukuchi & Duarte (2018), *A public data set of overground and treadmill walking kinematics and
kinetics in healthy individuals*, PeerJ 6:e4640; files on figshare, DOI 10.6084/m9.figshare.5722711, CC BY 4.0
(the WBDS set: subject table ``WBDSinfo.*``, trial text files in ``WBDSascii.zip``, C3D files in another archive).

How it works (standard library only: :mod:`urllib`, :mod:`hashlib`, :mod:`zipfile`, :mod:`tarfile`):

1. ``GET {api}/articles/{id}`` of the figshare public API v2 lists the files (``name``, ``size``, ``download_url``,
   ``computed_md5``/``supplied_md5``, ``is_link_only``). The API base is ``--api``, else the environment variable
   ``GAITMODELS_FIGSHARE_API``, else ``https://api.figshare.com/v2``.
2. Each selected file is streamed to ``NAME.part`` and renamed to ``NAME`` only after its size and MD5 match the
   metadata. An existing ``.part`` is resumed with an HTTP ``Range`` request; if the server answers with the whole
   file (status 200) or a range that does not start where the ``.part`` ends, the file restarts from byte 0.
   A transfer that breaks after receiving data is resumed in the same run (``retries`` times); one that receives
   nothing fails at once with a :class:`~gaitmodels.errors.DownloadError` (offline). A complete file whose size
   and MD5 already match is skipped.
3. Zip and tar archives are checked before anything is written: absolute paths, ``..`` components, drive letters,
   symlinks, hard links, device files and names that cannot be written safely (control characters, a component
   over 255 bytes) are refused, and so are members over :data:`MAX_MEMBER_BYTES`, a zip member compressed more
   than :data:`MAX_COMPRESSION_RATIO` : 1 (a zip bomb), and an archive that would not fit the free space of the
   target (nothing is extracted from such an archive). Members already
   present with the right size are not written again, so extraction is idempotent. An archive whose members share
   one top-level folder is extracted into DIR; otherwise into ``DIR/<archive name without suffix>``.

Hostile servers: only ``http``/``https`` URLs are followed (API base, download URLs and redirects; a ``file://``
or ``ftp://`` URL is refused), the article metadata may be at most :data:`MAX_METADATA_BYTES`, its file sizes must
be whole numbers of bytes from 0 to :data:`MAX_FILE_BYTES`, and the whole fetch has a wall-clock limit
(``max_time_s``, ``--max-time``) besides the per-read timeout, so a server sending one byte a second cannot hold it
for ever (a ``.part`` file cut off by the limit resumes on the next run).
"""

from __future__ import annotations

import fnmatch
import hashlib
import http.client
import json
import math
import os
import shlex
import shutil
import socket
import stat
import tarfile
import threading
import time
import unicodedata
import urllib.error
import urllib.parse
import urllib.request
import zipfile
import zlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path, PurePosixPath
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, DownloadColumn, Progress, TextColumn, TimeRemainingColumn, TransferSpeedColumn

from gaitmodels.errors import DownloadError, InvalidParameterError

DEFAULT_API = "https://api.figshare.com/v2"
API_ENV_VAR = "GAITMODELS_FIGSHARE_API"
DEFAULT_TIMEOUT_S = 30.0
CHUNK_BYTES = 1 << 20
USER_AGENT = "gaitmodels-fetch/0.1 (python urllib)"
DEFAULT_MAX_TIME_S = 6 * 3600.0
MAX_METADATA_BYTES = 16 * 2**20
MAX_FILE_BYTES = 2**40
MAX_MEMBER_BYTES = 16 * 2**30
MAX_COMPRESSION_RATIO = 200.0
"""Largest uncompressed : compressed size of a zip member over 1 MiB (text compresses ~5-10 : 1; zeros 1000 : 1)."""
ARCHIVE_SUFFIXES = (".zip", ".tar", ".tar.gz", ".tgz", ".tar.bz2", ".tbz2", ".tar.xz", ".txz")


@dataclass(frozen=True)
class DatasetSpec:
    """A data set published as one figshare article."""

    key: str
    article_id: int
    doi: str
    license: str
    citation: str
    subject_info_glob: str
    """Glob (file name) of the subject-information table(s)."""
    marker_glob: str
    """Glob (file name) of the marker trial files; the force file is found by the readers' naming rules."""
    force_glob: str


DATASETS: dict[str, DatasetSpec] = {
    "fukuchi": DatasetSpec(
        key="fukuchi",
        article_id=5722711,
        doi="10.6084/m9.figshare.5722711",
        license="CC BY 4.0",
        citation=(
            "Fukuchi CA, Fukuchi RK, Duarte M (2018). A public dataset of overground and treadmill walking "
            "kinematics and kinetics in healthy individuals. PeerJ 6:e4640."
        ),
        subject_info_glob="WBDSinfo*",
        marker_glob="WBDS*walk*mkr.txt",
        force_glob="WBDS*walk*grf.txt",
    ),
}


@dataclass(frozen=True)
class RemoteFile:
    """One file of a figshare article, as the API lists it."""

    name: str
    size: int
    url: str
    md5: str | None
    """``computed_md5``, else ``supplied_md5``; ``None`` when figshare gives neither
    (then only the size is checked)."""


@dataclass(frozen=True)
class ExtractResult:
    """What :func:`safe_extract` did with one archive."""

    archive: Path
    directory: Path
    n_members: int
    n_written: int


@dataclass(frozen=True)
class FileResult:
    """Outcome for one downloaded file: ``status`` is ``downloaded``, ``resumed`` or ``skipped``
    (already verified)."""

    name: str
    path: Path
    size: int
    status: str
    bytes_transferred: int
    md5_verified: bool
    extracted: ExtractResult | None = None


@dataclass(frozen=True)
class FetchSummary:
    """Result of :func:`fetch`: per-file outcomes and where the subject information and trial files are."""

    dataset: str
    doi: str
    license: str
    directory: Path
    api: str
    files: tuple[FileResult, ...]
    bytes_transferred: int
    subject_info: tuple[Path, ...]
    n_marker_files: int
    n_force_files: int
    example_trial: Path | None
    cycles_command: str | None
    study_command: str | None


# --- metadata ------------------------------------------------------------------------------------------------


def resolve_api(api: str | None = None) -> str:
    """API base URL: ``api`` if given, else ``$GAITMODELS_FIGSHARE_API``, else :data:`DEFAULT_API` (no trailing /)."""
    base = api or os.environ.get(API_ENV_VAR) or DEFAULT_API
    return base.rstrip("/")


def _offline_error(what: str, url: str, reason: object) -> DownloadError:
    return DownloadError(
        f"cannot reach {url} ({what}): {reason}. There is no connection to the server (offline, DNS failure, "
        f"firewall or server down). Check the network, or point --api / ${API_ENV_VAR} at a reachable figshare "
        "API, then rerun the same command: finished files are kept and partial ones (*.part) resume."
    )


def _web_url(url: object, what: str) -> str:
    """``url`` if it is an http(s) URL with a host (non-ASCII path characters percent-encoded); DownloadError
    otherwise (``file://`` would copy a local file into the target, ``ftp://`` and others are not figshare)."""
    text = str(url)
    parts = urllib.parse.urlsplit(text)
    if parts.scheme.lower() not in ("http", "https") or not parts.netloc:
        raise DownloadError(f"{what} {text!r} is not an http(s) URL; only http:// and https:// are fetched "
                            f"(check --api / ${API_ENV_VAR}, or the article's metadata)")
    try:
        parts.netloc.encode("ascii")
    except UnicodeEncodeError:
        raise DownloadError(f"{what} {text!r}: the host name is not ASCII; give it in its IDNA (xn--) form") from None
    quote = "/%:@!$&'()*+,;=-._~"
    return urllib.parse.urlunsplit(parts._replace(path=urllib.parse.quote(parts.path, safe=quote),
                                                  query=urllib.parse.quote(parts.query, safe=quote + "?")))


class _WebRedirects(urllib.request.HTTPRedirectHandler):
    """Follow redirects to http(s) URLs only."""

    def redirect_request(self, req, fp, code, msg, headers, newurl):  # type: ignore[no-untyped-def]
        _web_url(newurl, f"redirect from {req.full_url} to")
        return super().redirect_request(req, fp, code, msg, headers, newurl)


_OPENER = urllib.request.build_opener(_WebRedirects)
_NO_DEADLINE = (math.inf, math.inf)


class _Watched:
    """The sockets of one request, shut down when its deadline passes (:func:`_request`)."""

    def __init__(self) -> None:
        self.sockets: list[socket.socket] = []
        self.expired = threading.Event()

    def add(self, sock: socket.socket) -> None:
        self.sockets.append(sock)
        if self.expired.is_set():
            self.expire()

    def expire(self) -> None:
        self.expired.set()
        for sock in self.sockets:
            try:  # the plain socket's shutdown: the blocked read in the other thread returns at once
                socket.socket.shutdown(sock, socket.SHUT_RDWR)
            except OSError:  # already closed
                pass

    def connection(self, base: type[http.client.HTTPConnection]) -> type[http.client.HTTPConnection]:
        watched = self

        class Connection(base):  # type: ignore[valid-type, misc]
            def connect(self) -> None:
                super().connect()
                watched.add(self.sock)

        return Connection


def _watched_opener(watched: _Watched) -> urllib.request.OpenerDirector:
    class Http(urllib.request.HTTPHandler):
        def http_open(self, req: urllib.request.Request) -> http.client.HTTPResponse:
            return self.do_open(watched.connection(http.client.HTTPConnection), req)

    class Https(urllib.request.HTTPSHandler):
        def https_open(self, req: urllib.request.Request) -> http.client.HTTPResponse:
            return self.do_open(watched.connection(http.client.HTTPSConnection), req, context=self._context)

    return urllib.request.build_opener(_WebRedirects, Http, Https)


def _request(url: str, timeout_s: float, headers: dict[str, str] | None = None,
             deadline: tuple[float, float] = _NO_DEADLINE, what: str = "") -> http.client.HTTPResponse:
    """The response of GET ``url`` once its status line and headers have arrived.

    ``deadline`` (monotonic time, the limit in s for the message) bounds the whole exchange up to the headers: a
    server trickling them a byte at a time meets each per-read ``timeout_s`` yet never finishes, so a timer shuts
    the connection down at the deadline (DownloadError naming ``what``). The body is the caller's to time
    (``read1`` and the clock)."""
    req = urllib.request.Request(_web_url(url, "URL"), headers={"User-Agent": USER_AGENT, **(headers or {})})
    if not math.isfinite(deadline[0]):
        return _OPENER.open(req, timeout=timeout_s)
    watched = _Watched()
    timer = threading.Timer(max(0.0, deadline[0] - time.monotonic()), watched.expire)
    timer.daemon = True
    timer.start()
    try:
        resp = _watched_opener(watched).open(req, timeout=timeout_s)
    except (urllib.error.URLError, OSError, http.client.HTTPException):
        if watched.expired.is_set():
            raise _deadline_error(what or url, deadline[1]) from None
        raise
    finally:
        timer.cancel()
    if watched.expired.is_set():  # the shutdown read as the end of the headers: a response cut short
        resp.close()
        raise _deadline_error(what or url, deadline[1])
    return resp


def _deadline_error(what: str, max_time_s: float) -> DownloadError:
    return DownloadError(f"{what}: the fetch took longer than its {max_time_s:g} s limit (a server this slow may be "
                         "stalling on purpose); partial files (*.part) are kept — rerun to resume, or raise "
                         "--max-time")


def _read_capped(resp: Any, url: str, deadline: float, max_time_s: float) -> bytes:
    """The body of the metadata response: at most :data:`MAX_METADATA_BYTES`, read before ``deadline``."""
    body = bytearray()
    while chunk := resp.read1(CHUNK_BYTES):
        body += chunk
        if len(body) > MAX_METADATA_BYTES:
            raise DownloadError(f"{url}: the article metadata is larger than {MAX_METADATA_BYTES // 2**20} MB, "
                                f"which no figshare article is; check --api / ${API_ENV_VAR}")
        if time.monotonic() > deadline:
            raise _deadline_error(f"{url} (article metadata)", max_time_s)
    return bytes(body)


def _size(value: object, name: object, url: str) -> int:
    """A file size from the metadata: a whole number of bytes, 0 to :data:`MAX_FILE_BYTES`."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise DownloadError(f"{url}: file {name!r} has size {value!r}, not a number of bytes")
    try:
        size = int(value)
    except (ValueError, OverflowError):
        size = -1
    if size < 0 or size > MAX_FILE_BYTES or (isinstance(value, float) and size != value):
        raise DownloadError(f"{url}: file {name!r} has size {value!r}, not a whole number of bytes from 0 to "
                            f"{MAX_FILE_BYTES // 2**40} TB; the article metadata is corrupt")
    return size


def _unwritable(component: str) -> str | None:
    """Why one path component cannot be written safely on common file systems, or None: control characters (a
    newline or an escape sequence in a name fools terminals and scripts), more than 255 bytes in UTF-8."""
    if any(unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") for ch in component):
        return "holds control or invisible formatting characters"
    if len(component.encode("utf-8", "surrogatepass")) > 255:
        return "is longer than 255 bytes"
    return None


def _safe_name(name: object, source: str) -> str:
    """A remote file name used as a local file name: one path component, no traversal, writable (non-ASCII
    letters are fine)."""
    if not isinstance(name, str) or not name or name in (".", "..") or "/" in name or "\\" in name or "\0" in name:
        raise DownloadError(
            f"{source}: file name {name!r} is not a plain file name (empty, or contains a path separator or '..'); "
            "refusing to write it. Report this to the data set's maintainers."
        )
    why = _unwritable(name)
    if why:
        raise DownloadError(f"{source}: file name {name!r} {why}; refusing to write it. Report this to the data "
                            "set's maintainers.")
    return unicodedata.normalize("NFC", name)


def list_files(article_id: int, api: str | None = None, timeout_s: float = DEFAULT_TIMEOUT_S, *,
               max_time_s: float = DEFAULT_MAX_TIME_S) -> list[RemoteFile]:
    """Files of a public figshare article, from ``GET {api}/articles/{article_id}`` (its ``files`` list).

    Raises
    ------
    DownloadError
        Not an http(s) API, no connection, HTTP error, a response over :data:`MAX_METADATA_BYTES` or slower than
        ``max_time_s``, or one that is not the figshare article JSON (sizes negative or not whole, names unsafe).
    """
    url = f"{_web_url(resolve_api(api), 'figshare API base').rstrip('/')}/articles/{article_id}"
    deadline = time.monotonic() + max_time_s
    try:
        with _request(url, timeout_s, deadline=(deadline, max_time_s), what=f"{url} (article metadata)") as resp:
            body = _read_capped(resp, url, deadline, max_time_s)
    except urllib.error.HTTPError as exc:
        raise DownloadError(
            f"figshare API {url} answered HTTP {exc.code} {exc.reason}; check the article id and the API base "
            f"(--api / ${API_ENV_VAR}), then rerun."
        ) from exc
    except (urllib.error.URLError, OSError, http.client.HTTPException) as exc:
        raise _offline_error("article metadata", url, getattr(exc, "reason", exc)) from exc
    try:
        doc = json.loads(body)
        entries = doc["files"] if isinstance(doc, dict) else doc
        if not isinstance(entries, list):
            raise TypeError("'files' is not a list")
        files = []
        for entry in entries:
            if entry.get("is_link_only"):
                raise DownloadError(
                    f"{url}: file {entry.get('name')!r} is only a link to another site "
                    f"({entry.get('download_url')}); download it by hand or leave it out with --only."
                )
            md5 = entry.get("computed_md5") or entry.get("supplied_md5") or None
            files.append(
                RemoteFile(
                    name=_safe_name(entry["name"], url),
                    size=_size(entry["size"], entry["name"], url),
                    url=_web_url(entry["download_url"], f"{url}: download URL of {entry['name']!r}"),
                    md5=str(md5).lower() if md5 else None,
                )
            )
    except DownloadError:
        raise
    except (ValueError, TypeError, KeyError, AttributeError, RecursionError) as exc:
        raise DownloadError(
            f"{url}: not a figshare article document (expected JSON with a 'files' list of objects with name, size, "
            f"download_url; problem: {exc!r}). Check --api / ${API_ENV_VAR}."
        ) from exc
    return files


def select_files(files: Sequence[RemoteFile], only: Sequence[str] = ()) -> list[RemoteFile]:
    """Files whose name matches any ``only`` glob (case-insensitive); all files when ``only`` is empty.

    Raises
    ------
    InvalidParameterError
        A pattern matches no file (the message lists the available names).
    """
    if not only:
        return list(files)
    for pattern in only:
        if not any(fnmatch.fnmatchcase(f.name.lower(), pattern.lower()) for f in files):
            names = ", ".join(f.name for f in files) or "(none)"
            raise InvalidParameterError(f"--only {pattern!r} matches no file of the article; files: {names}")
    return [f for f in files if any(fnmatch.fnmatchcase(f.name.lower(), p.lower()) for p in only)]


# --- download --------------------------------------------------------------------------------------------------


def md5_of(path: Path) -> str:
    """Hex MD5 of a file, read in 1 MiB chunks."""
    h = hashlib.md5()  # noqa: S324 (figshare publishes MD5; integrity check, not security)
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(CHUNK_BYTES), b""):
            h.update(chunk)
    return h.hexdigest()


def _is_complete(path: Path, rf: RemoteFile) -> bool:
    return path.is_file() and path.stat().st_size == rf.size and (rf.md5 is None or md5_of(path) == rf.md5)


class _Interrupted(Exception):
    """A transfer broke off; ``progressed`` says whether this attempt received any bytes."""

    def __init__(self, reason: object, progressed: bool) -> None:
        super().__init__(str(reason))
        self.progressed = progressed


ProgressHook = Callable[[int], None]
"""Called with the number of bytes just written (negative to rewind after a restart from byte 0)."""


def _range_start(content_range: str | None) -> int | None:
    """Start byte of a ``Content-Range: bytes START-END/TOTAL`` header, ``None`` if absent or unreadable."""
    try:
        unit, spec = (content_range or "").split(" ", 1)
        return int(spec.split("-", 1)[0]) if unit == "bytes" else None
    except ValueError:
        return None


def _transfer_once(rf: RemoteFile, part: Path, timeout_s: float, advance: ProgressHook,
                   deadline: tuple[float, float] = _NO_DEADLINE) -> int:
    """One HTTP request appending to ``part`` (resumed with Range when it has bytes); returns bytes received.
    ``deadline``: (monotonic time, the limit in s for the message) after which the transfer stops."""
    offset = part.stat().st_size if part.exists() else 0
    if offset > rf.size:  # longer than the file can be: not ours
        advance(-rf.size)
        part.unlink()
        offset = 0
    headers = {"Range": f"bytes={offset}-"} if offset else {}
    received = 0
    try:
        resp = _request(rf.url, timeout_s, headers, deadline, f"{rf.name}: download from {rf.url}")
    except urllib.error.HTTPError as exc:
        if exc.code == 416 and offset:  # range not satisfiable: the .part is full length, or else not ours
            if offset == rf.size:
                return 0
            advance(-offset)
            part.unlink()
            return _transfer_once(rf, part, timeout_s, advance, deadline)
        raise DownloadError(
            f"{rf.name}: download from {rf.url} failed with HTTP {exc.code} {exc.reason}; rerun later "
            "(partial data in the .part file resumes)."
        ) from exc
    except (urllib.error.URLError, OSError, http.client.HTTPException) as exc:
        raise _Interrupted(getattr(exc, "reason", exc), progressed=False) from exc
    with resp:
        resumed = offset > 0 and resp.status == 206 and _range_start(resp.headers.get("Content-Range")) == offset
        if offset and not resumed:  # server ignored the Range (or answered another one): restart cleanly
            advance(-offset)
            offset = 0
        try:
            with part.open("ab" if resumed else "wb") as fh:
                for chunk in iter(lambda: resp.read1(CHUNK_BYTES), b""):  # read1: one recv, so the clock is seen
                    if time.monotonic() > deadline[0]:
                        raise _deadline_error(f"{rf.name}: download from {rf.url}", deadline[1])
                    if offset + received + len(chunk) > rf.size:
                        fh.close()
                        part.unlink()
                        raise DownloadError(
                            f"{rf.name}: the server sent more than the {rf.size} bytes the metadata states; the "
                            "partial file was removed. Rerun to download it again; if it recurs, the article "
                            "metadata is inconsistent."
                        )
                    fh.write(chunk)
                    received += len(chunk)
                    advance(len(chunk))
        except (OSError, http.client.HTTPException) as exc:
            raise _Interrupted(exc, progressed=received > 0) from exc
    return received


def download_file(
    rf: RemoteFile,
    directory: Path,
    *,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    retries: int = 3,
    advance: ProgressHook | None = None,
    deadline: tuple[float, float] = _NO_DEADLINE,
) -> FileResult:
    """Download ``rf`` into ``directory`` with resume, size and MD5 checks; skip it if already complete.

    A transfer that breaks after receiving bytes is resumed up to ``retries`` times in this call; none goes on
    after ``deadline`` (monotonic time, the limit in s for the message).

    Raises
    ------
    DownloadError
        No connection, HTTP error, interruption after all retries (the ``.part`` file stays for the next run),
        size or MD5 mismatch (the bad ``.part`` is removed so a rerun downloads afresh).
    """
    advance = advance or (lambda n: None)
    directory.mkdir(parents=True, exist_ok=True)
    final = directory / rf.name
    part = directory / f"{rf.name}.part"
    if _is_complete(final, rf):
        return FileResult(rf.name, final, rf.size, "skipped", 0, rf.md5 is not None)
    had_part = part.exists() and part.stat().st_size > 0
    if had_part:
        advance(min(part.stat().st_size, rf.size))
    received = 0
    attempt = 0
    while True:
        try:
            received += _transfer_once(rf, part, timeout_s, advance, deadline)
        except _Interrupted as exc:
            have = part.stat().st_size if part.exists() else 0
            if not exc.progressed:
                raise _offline_error(f"download of {rf.name}", rf.url, exc) from exc
            if attempt >= retries:
                raise DownloadError(
                    f"{rf.name}: transfer interrupted after {have} of {rf.size} bytes ({exc}) and {retries} "
                    f"resume attempts. The partial file {part} is kept: rerun the same command to resume it."
                ) from exc
            attempt += 1
            continue
        have = part.stat().st_size if part.exists() else 0
        if have < rf.size and received and attempt < retries:  # closed early without an error: resume
            attempt += 1
            continue
        break
    if have != rf.size:
        raise DownloadError(
            f"{rf.name}: size mismatch, expected {rf.size} bytes, got {have}. The partial file {part} is kept: "
            "rerun the same command to resume it."
        )
    if rf.md5 is not None:
        got = md5_of(part)
        if got != rf.md5:
            part.unlink()
            raise DownloadError(
                f"{rf.name}: MD5 mismatch, expected {rf.md5}, got {got}; the corrupt download was removed. "
                "Rerun the same command to download it again."
            )
    os.replace(part, final)
    return FileResult(rf.name, final, rf.size, "resumed" if had_part else "downloaded", received, rf.md5 is not None)


# --- archives --------------------------------------------------------------------------------------------------


def is_archive(path: Path) -> bool:
    """True for names ending in a zip or tar suffix (see :data:`ARCHIVE_SUFFIXES`)."""
    return path.name.lower().endswith(ARCHIVE_SUFFIXES)


def _archive_stem(path: Path) -> str:
    lower = path.name.lower()
    suffix = next(s for s in ARCHIVE_SUFFIXES if lower.endswith(s))
    return path.name[: -len(suffix)]


def _member_parts(archive: Path, name: str) -> tuple[str, ...]:
    """Path components of an archive member, refusing absolute paths, drive letters and ``..``."""
    norm = name.replace("\\", "/")
    parts = tuple(p for p in PurePosixPath(norm).parts if p not in ("", "."))
    if norm.startswith("/") or (len(norm) > 1 and norm[1] == ":") or ".." in parts or "\0" in norm:
        raise DownloadError(
            f"{archive}: member {name!r} would be written outside the target folder (absolute path, drive letter "
            "or '..'); nothing was extracted from this archive. The archive is unsafe: do not extract it by hand."
        )
    for p in parts:
        why = _unwritable(p)
        if why:
            raise DownloadError(f"{archive}: member {name!r}: the name {why}, so it cannot be written safely; "
                                "nothing was extracted from this archive.")
    return parts


def _check_size(archive: Path, name: str, size: int, packed: int | None) -> None:
    """Refuse a member over :data:`MAX_MEMBER_BYTES` or (zip) compressed more than :data:`MAX_COMPRESSION_RATIO`."""
    if size > MAX_MEMBER_BYTES:
        raise DownloadError(f"{archive}: member {name!r} unpacks to {size / 2**30:.1f} GB, more than the "
                            f"{MAX_MEMBER_BYTES / 2**30:.0f} GB limit of one file; nothing was extracted from this "
                            "archive.")
    if packed is not None and size > 2**20 and size > MAX_COMPRESSION_RATIO * max(packed, 1):
        raise DownloadError(f"{archive}: member {name!r} unpacks {size:,} bytes from {packed:,} (more than "
                            f"{MAX_COMPRESSION_RATIO:.0f} : 1, a zip bomb, not a recording); nothing was extracted "
                            "from this archive.")


@dataclass(frozen=True)
class _Member:
    parts: tuple[str, ...]
    is_dir: bool
    size: int
    open: Callable[[], Any]


def _zip_members(archive: Path, zf: zipfile.ZipFile) -> Iterator[_Member]:
    for info in zf.infolist():
        mode = info.external_attr >> 16
        if stat.S_ISLNK(mode):
            raise DownloadError(
                f"{archive}: member {info.filename!r} is a symbolic link; links are refused (they can point outside "
                "the target folder). Nothing was extracted from this archive."
            )
        parts = _member_parts(archive, info.filename)
        _check_size(archive, info.filename, info.file_size, info.compress_size)
        yield _Member(parts, info.is_dir(), info.file_size, lambda i=info: zf.open(i))


def _tar_members(archive: Path, tf: tarfile.TarFile) -> Iterator[_Member]:
    for info in tf.getmembers():
        if not (info.isfile() or info.isdir()):
            raise DownloadError(
                f"{archive}: member {info.name!r} is a link or special file; only regular files and folders are "
                "accepted. Nothing was extracted from this archive."
            )
        parts = _member_parts(archive, info.name)
        _check_size(archive, info.name, info.size, None)
        yield _Member(parts, info.isdir(), info.size, lambda i=info: tf.extractfile(i))


def _extract_members(archive: Path, members: list[_Member], directory: Path) -> ExtractResult:
    tops = {m.parts[0] for m in members if m.parts}
    single_top = len(tops) == 1 and all(len(m.parts) > 1 or m.is_dir for m in members if m.parts)
    root = directory if single_top else directory / _archive_stem(archive)
    todo = [m for m in members if m.parts and not m.is_dir]
    need = sum(m.size for m in todo
               if not ((t := root.joinpath(*m.parts)).is_file() and t.stat().st_size == m.size))
    if archive.suffix.lower() != ".zip" and need > 2**20 and need > MAX_COMPRESSION_RATIO * archive.stat().st_size:
        raise DownloadError(f"{archive}: unpacks {need:,} bytes from {archive.stat().st_size:,} (more than "
                            f"{MAX_COMPRESSION_RATIO:.0f} : 1, an archive bomb); nothing was extracted from it.")
    probe = root
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    free = shutil.disk_usage(probe).free
    if need + 64 * 2**20 > free:
        raise DownloadError(f"{archive}: extracting needs {need / 2**20:,.0f} MB (+64 MB to spare) but {probe} has "
                            f"{free / 2**20:,.0f} MB free; free space (or extract elsewhere), then rerun — nothing "
                            "was extracted.")
    written = 0
    for m in members:
        if not m.parts:
            continue
        target = root.joinpath(*m.parts)
        if m.is_dir:
            target.mkdir(parents=True, exist_ok=True)
            continue
        if target.is_file() and target.stat().st_size == m.size:
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(target.name + ".extracting")
        try:
            with m.open() as src, tmp.open("wb") as dst:
                shutil.copyfileobj(src, dst, CHUNK_BYTES)
            os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)
        written += 1
    return ExtractResult(archive, root, sum(not m.is_dir for m in members), written)


def safe_extract(archive: Path, directory: Path) -> ExtractResult:
    """Extract a zip or tar archive below ``directory``, refusing any member that could land outside it.

    Every member is checked before anything is written; members already present with the right size are skipped.

    Raises
    ------
    DownloadError
        Unsafe member (absolute, ``..``, drive letter, symlink, hard link, device), or a corrupt archive.
    """
    try:
        if zipfile.is_zipfile(archive):
            with zipfile.ZipFile(archive) as zf:
                return _extract_members(archive, list(_zip_members(archive, zf)), directory)
        if tarfile.is_tarfile(archive):
            with tarfile.open(archive) as tf:
                return _extract_members(archive, list(_tar_members(archive, tf)), directory)
    except DownloadError:
        raise
    except (zipfile.BadZipFile, tarfile.TarError, EOFError, OSError, RuntimeError, zlib.error) as exc:
        raise DownloadError(
            f"{archive}: corrupt archive ({exc}); delete it and rerun to download it again."
        ) from exc
    raise DownloadError(f"{archive}: not a zip or tar archive; delete it and rerun, or use --no-extract.")


# --- whole data set --------------------------------------------------------------------------------------------


def dataset_spec(dataset: str) -> DatasetSpec:
    """The :class:`DatasetSpec` of a known data set key.

    Raises
    ------
    InvalidParameterError
        Unknown key (the message lists the known ones).
    """
    try:
        return DATASETS[dataset.lower()]
    except KeyError:
        raise InvalidParameterError(
            f"unknown data set {dataset!r}; known data sets: {', '.join(sorted(DATASETS))}"
        ) from None


def _locate(spec: DatasetSpec, directory: Path) -> tuple[tuple[Path, ...], list[Path], list[Path]]:
    def found(pattern: str) -> list[Path]:
        return sorted(
            p for p in directory.rglob("*")
            if p.is_file() and fnmatch.fnmatchcase(p.name.lower(), pattern.lower())
        )

    info = tuple(p for p in found(spec.subject_info_glob) if not p.name.endswith(".part"))
    return info, found(spec.marker_glob), found(spec.force_glob)


def fetch(
    dataset: str,
    directory: Path,
    *,
    only: Sequence[str] = (),
    extract: bool = True,
    api: str | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    retries: int = 3,
    show_progress: bool = True,
    console: Console | None = None,
    max_time_s: float = DEFAULT_MAX_TIME_S,
) -> FetchSummary:
    """Download (and extract) a data set into ``directory``; see the module docstring for the procedure.

    Parameters
    ----------
    dataset
        Key in :data:`DATASETS` (``"fukuchi"``).
    directory
        Target folder (created). Downloads, ``.part`` files and extracted archives all stay below it.
    only
        File-name globs (case-insensitive); each must match at least one file. Empty: every file of the article.
    extract
        Extract zip/tar archives after they are verified.
    api
        figshare API base URL; default ``$GAITMODELS_FIGSHARE_API`` or :data:`DEFAULT_API`.
    timeout_s
        Socket timeout per connect/read, seconds.
    retries
        Resume attempts per file after a transfer breaks off mid-way.
    show_progress
        Show a rich progress bar per file (bytes, speed) on ``console`` (default: a stderr console).
    max_time_s
        Wall-clock limit of the whole fetch (metadata and downloads), seconds; partial files resume on a rerun.
    """
    if not (math.isfinite(timeout_s) and timeout_s > 0):
        raise InvalidParameterError(f"--timeout must be a finite number of seconds > 0, got {timeout_s}")
    if not (math.isfinite(max_time_s) and max_time_s > 0):
        raise InvalidParameterError(f"--max-time must be a finite number of seconds > 0, got {max_time_s}")
    if retries < 0:
        raise InvalidParameterError(f"retries must be >= 0, got {retries}")
    spec = dataset_spec(dataset)
    base = resolve_api(api)
    directory = Path(directory)
    deadline = (time.monotonic() + max_time_s, max_time_s)
    selected = select_files(list_files(spec.article_id, base, timeout_s, max_time_s=max_time_s), only)
    results: list[FileResult] = []
    progress = Progress(
        TextColumn("{task.description}"), BarColumn(), DownloadColumn(), TransferSpeedColumn(),
        TimeRemainingColumn(), console=console or Console(stderr=True), disable=not show_progress,
    )
    with progress:
        for rf in selected:
            task = progress.add_task(rf.name, total=rf.size)
            result = download_file(
                rf, directory, timeout_s=timeout_s, retries=retries, deadline=deadline,
                advance=lambda n, t=task: progress.advance(t, n),
            )
            progress.update(task, completed=rf.size)
            if extract and is_archive(result.path):
                progress.update(task, description=f"{rf.name} (extracting)")
                result = replace(result, extracted=safe_extract(result.path, directory))
                progress.update(task, description=rf.name)
            results.append(result)
    info, markers, forces = _locate(spec, directory)
    example = next((p for p in markers if "walkT" in p.name), markers[0] if markers else None)
    # next steps: the subject information gives mass, leg length and belt speeds (WBDSinfo layout)
    table = next((p for p in info if p.suffix.lower() == ".csv"), info[0] if info else None)
    subjects = f"--subjects {shlex.quote(str(table))}" if table else "--mass KG"
    command = f"gaitmodels cycles {shlex.quote(str(example))} {subjects}" if example else None
    study = (f"gaitmodels study run {shlex.quote(str(example.parent))} {subjects} --db wbds.sqlite"
             if example and table else None)  # fmt: skip
    return FetchSummary(
        dataset=spec.key, doi=spec.doi, license=spec.license, directory=directory, api=base,
        files=tuple(results), bytes_transferred=sum(r.bytes_transferred for r in results),
        subject_info=info, n_marker_files=len(markers), n_force_files=len(forces),
        example_trial=example, cycles_command=command, study_command=study,
    )
