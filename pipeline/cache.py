"""Content-addressed cache of stage outputs (greens.nc, springs.nc, contact.nc, ...).

A stage's output is stored under ``<cache>/<stage>/<key>.nc`` with a JSON manifest
``<key>.json`` beside it. The key is the sha256 of the stage's name, the TOML text of exactly the
config sections the stage reads (defaults filled in), the hashes of its inputs (a road file's
sha256, the keys of upstream stages) and the package version, so that any change that could change
the result gives a new key, and nothing else does.

Writes are atomic in two steps: the dataset goes to a temporary file that is renamed into place
(:func:`tyreroad.ncio.write_dataset`), then the manifest (with the file's sha256 and size) is
written the same way. An entry counts only when its manifest exists and matches the file, so a run
killed at any moment leaves either a complete entry or an ignored orphan. Every read re-hashes the
file and opens it; a damaged entry is deleted and recomputed, never served.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import hashlib
import json
import os
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import netCDF4
import xarray as xr

from tyreroad import __version__
from tyreroad.ncio import sha256_file, write_dataset, write_text

MANIFEST_VERSION = 1
ENV_VAR = "TYREROAD_CACHE"

# Entries this process has verified: path -> (size, mtime_ns, sha256). A sweep looks the same
# greens entry up once per case; hashing and opening it again is only needed if it changed.
_VERIFIED: dict[Path, tuple[int, int, str]] = {}


def default_directory() -> Path:
    """``$TYREROAD_CACHE`` if set, else ``~/.cache/tyreroad``."""
    env = os.environ.get(ENV_VAR)
    return Path(env).expanduser() if env else Path("~/.cache/tyreroad").expanduser()


def resolve_directory(
    cli_dir: str | os.PathLike | None,
    config_dir: str | None = None,
    base_dir: Path | None = None,
) -> Path:
    """The cache folder.

    ``--cache-dir``, else ``[cache] directory`` (relative to the config file's folder), else
    ``$TYREROAD_CACHE``, else ``~/.cache/tyreroad``.

    Parameters
    ----------
    cli_dir : str or os.PathLike, optional
        ``--cache-dir``.
    config_dir : str, optional
        ``[cache] directory``.
    base_dir : Path, optional
        The config file's folder.

    Returns
    -------
    Path
        The folder (not created).
    """
    if cli_dir is not None:
        return Path(cli_dir).expanduser().resolve()
    if config_dir:
        path = Path(config_dir).expanduser()
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        return path.resolve()
    return default_directory().resolve()


def stage_key(stage: str, config_toml: str, inputs: Mapping[str, str] | None = None) -> str:
    """Cache key of a stage run: sha256 over the stage name, config TOML, input hashes and version.

    Parameters
    ----------
    stage : str
        The stage name.
    config_toml : str
        The TOML of exactly the config sections the stage reads (defaults filled in).
    inputs : Mapping, optional
        Input name -> sha256 (files, or the keys of earlier stages).

    Returns
    -------
    str
        Hex digest.
    """
    payload = {
        "stage": stage,
        "config": config_toml,
        "inputs": dict(sorted((inputs or {}).items())),
        "version": __version__,
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _opens_as(path: Path, kind: str) -> str | None:
    """None if ``path`` opens as a netCDF file of ``tyreroad_kind`` ``kind``, else the problem.

    The sha256 already proves the bytes are those written; this catches an entry that was
    never a valid dataset of this stage (copied in by hand, or from another tool), cheaply:
    the header is read, the data are not.
    """
    try:
        with netCDF4.Dataset(path) as handle:
            found = getattr(handle, "tyreroad_kind", None)
    except OSError as exc:
        return f"not a readable netCDF file ({exc})"
    if found != kind:
        return f"a {found or 'foreign'} dataset, expected {kind}"
    return None


@dataclass(frozen=True)
class Entry:
    """One cache entry as listed by ``tyreroad cache list``."""

    stage: str
    key: str
    path: Path
    size: int
    created: str
    valid: bool


class Cache:
    """A content-addressed store of stage datasets in ``directory``.

    Parameters
    ----------
    directory : str or PathLike
        The cache folder (one subfolder per stage).
    log : callable, optional
        Receives one-line messages (damaged entries, orphans removed).
    stages : iterable of str, optional
        The stage folders that :meth:`entries` lists and :meth:`clear` empties, in this order
        (``tyreroad cache`` passes the registry's stages); default: every subfolder present.
    """

    def __init__(
        self,
        directory: str | os.PathLike,
        log: Callable[[str], None] | None = None,
        stages: Iterable[str] | None = None,
    ):
        self.directory = Path(directory)
        self.log = log or (lambda message: None)
        self.stages = tuple(stages) if stages is not None else None

    def _stage_folders(self) -> list[Path]:
        if self.stages is not None:
            return [self.directory / stage for stage in self.stages]
        if not self.directory.is_dir():
            return []
        return sorted(p for p in self.directory.iterdir() if p.is_dir())

    def _paths(self, stage: str, key: str) -> tuple[Path, Path]:
        folder = self.directory / stage
        return folder / f"{key}.nc", folder / f"{key}.json"

    def _discard(self, stage: str, key: str, reason: str) -> None:
        data, manifest = self._paths(stage, key)
        for path in (manifest, data):  # manifest first: the entry stops counting at once
            try:
                path.unlink()
            except FileNotFoundError:
                pass
        self.log(f"cache: {stage} entry {key[:12]} was damaged ({reason}); deleted, recomputing")

    def lookup(self, stage: str, key: str) -> Path | None:
        """The path of a verified entry, or None (absent, or damaged and now deleted).

        Parameters
        ----------
        stage : str
            The stage name.
        key : str
            Its cache key (:func:`stage_key`).

        Returns
        -------
        Path or None
            The dataset file, its sha256 checked against the manifest and opened once.
        """
        data, manifest = self._paths(stage, key)
        if not manifest.exists():
            return None  # absent, or an orphan .nc of an interrupted store: not an entry
        try:
            info = json.loads(manifest.read_text())
            expected, size = info["sha256"], int(info["size"])
            version = info["manifest_version"]
            stored_key, stored_stage = info["key"], info["stage"]
        except (OSError, ValueError, KeyError, TypeError):
            self._discard(stage, key, "unreadable manifest")
            return None
        if stored_key != key or stored_stage != stage:
            # a valid entry of other inputs under this name (files swapped or copied by hand)
            self._discard(stage, key, f"it holds the {stored_stage} entry {str(stored_key)[:12]}")
            return None
        if version != MANIFEST_VERSION:
            self._discard(stage, key, f"manifest version {version}, expected {MANIFEST_VERSION}")
            return None
        if not data.exists():
            self._discard(stage, key, "dataset file missing")
            return None
        stat = data.stat()
        if _VERIFIED.get(data) == (stat.st_size, stat.st_mtime_ns, expected):
            return data  # verified by this process already and not touched since
        if stat.st_size != size or sha256_file(data) != expected:
            self._discard(stage, key, "sha256 does not match its manifest")
            return None
        problem = _opens_as(data, stage)
        if problem is not None:
            self._discard(stage, key, problem)
            return None
        _VERIFIED[data] = (stat.st_size, stat.st_mtime_ns, expected)
        return data

    def store(
        self,
        stage: str,
        key: str,
        ds: xr.Dataset,
        config_toml: str = "",
        inputs: Mapping[str, str] | None = None,
    ) -> Path:
        """Write a dataset as the entry ``stage/key`` (dataset, then manifest; both atomic).

        Parameters
        ----------
        stage : str
            The stage name.
        key : str
            Its cache key.
        ds : xarray.Dataset
            The dataset.
        config_toml : str, optional
            The config the key hashes, kept in the manifest.
        inputs : Mapping, optional
            Input name -> sha256, kept in the manifest.

        Returns
        -------
        Path
            The dataset file.
        """
        data, manifest = self._paths(stage, key)
        data.parent.mkdir(parents=True, exist_ok=True)
        if manifest.exists():  # a stale entry being replaced must not vouch for the new file
            manifest.unlink()
        write_dataset(ds, data)
        info = {
            "manifest_version": MANIFEST_VERSION,
            "stage": stage,
            "key": key,
            "sha256": sha256_file(data),
            "size": data.stat().st_size,
            "created": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "tyreroad_version": __version__,
            "inputs": dict(inputs or {}),
            "config": config_toml,
        }
        write_text(manifest, json.dumps(info, indent=1))
        return data

    def entries(self) -> list[Entry]:
        """All entries (manifest present), with a cheap validity check (size only)."""
        out = []
        for folder in self._stage_folders():
            stage = folder.name
            if not folder.is_dir():
                continue
            for manifest in sorted(folder.glob("*.json")):
                data = manifest.with_suffix(".nc")
                try:
                    info = json.loads(manifest.read_text())
                    created, size = info["created"], int(info["size"])
                except (OSError, ValueError, KeyError, TypeError):
                    created, size = "?", -1
                valid = data.exists() and data.stat().st_size == size
                out.append(Entry(stage, manifest.stem, data, max(size, 0), created, valid))
        return out

    def clear(self) -> int:
        """Delete every entry and orphan in the cache folder; return the number of files removed."""
        removed = 0
        for folder in self._stage_folders():
            if not folder.is_dir():
                continue
            for path in folder.iterdir():
                # only what the cache itself writes: <sha256>.nc/.json and their temporary files,
                # so a --cache-dir pointed at a results folder by mistake loses nothing else
                if path.is_file() and _is_cache_file(path.name):
                    path.unlink()
                    removed += 1
        return removed


_KEY = re.compile(r"\.?[0-9a-f]{64}\.(nc|json)(\..*\.tmp)?")


def _is_cache_file(name: str) -> bool:
    """Whether ``name`` is a cache entry (``<key>.nc``, ``<key>.json``) or a temporary of one."""
    return _KEY.fullmatch(name) is not None


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1024 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} GB"


def main_cache(args: argparse.Namespace, stages: Iterable[str] | None = None) -> int:
    """``tyreroad cache list|clear [--cache-dir DIR]``.

    Parameters
    ----------
    args : argparse.Namespace
        ``action`` (``list`` or ``clear``) and ``cache_dir``.
    stages : iterable of str, optional
        The stage folders to list or clear (the CLI passes the registry's stages).

    Returns
    -------
    int
        Exit status 0.
    """
    cache = Cache(resolve_directory(getattr(args, "cache_dir", None)), stages=stages)
    if args.action == "clear":
        removed = cache.clear()
        print(f"cache {cache.directory}: removed {removed} files")
        return 0
    entries = cache.entries()
    print(f"cache {cache.directory}: {len(entries)} entries")
    if entries:
        print(f"{'stage':<8} {'key':<14} {'size':>9}  {'created':<20}  state")
        for e in entries:
            state = "ok" if e.valid else "damaged (recomputed when next used)"
            print(f"{e.stage:<8} {e.key[:12]:<14} {_size(e.size):>9}  {e.created:<20}  {state}")
        total = sum(e.size for e in entries)
        print(f"total {_size(total)}")
    return 0
