"""The output folder of a sweep: its manifest (the files the sweep wrote, and the sweep's identity), its lock
(one writer at a time), and the rules for --resume and --force.

- OUT/sweep-manifest.json lists every file the sweep wrote there (relative paths) and the sweep's identity
  (`Sweep.identity`). `--force` removes exactly those files (and the folders the sweep made, once empty),
  never anything else; `--resume` continues only a folder with a manifest of the same sweep, and otherwise
  names the keys that differ.
- OUT/sweep.lock holds the pid, host and start time of the process writing the folder. A second sweep on
  the folder is refused while that process lives; a lock whose process is gone (same host) is stale and is
  taken over.
- A file the sweep is about to write that exists and is not in the manifest (a user's summary.md) makes the
  sweep refuse to start, before anything runs.
"""
from __future__ import annotations

import json
import os
import socket
import sys
import tempfile
import time
from pathlib import Path

from .spec import SweepError, identity_differences

MANIFEST_FILE = "sweep-manifest.json"
LOCK_FILE = "sweep.lock"
MANIFEST_FORMAT = 1


def check_writable(folder: Path, what: str = "--out") -> None:
    """SweepError unless a file can be created in `folder` (tried with a probe file, removed again)."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".safeplan-probe-", dir=folder)
    except OSError as exc:
        raise SweepError(f"{what} {folder}: cannot write there ({exc.strerror or exc}); choose a writable "
                         f"folder") from None
    os.close(fd)
    os.unlink(probe)


def _proc_start(pid: int) -> str | None:
    """The start time of process `pid` in clock ticks since boot (Linux /proc), None where unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]


def _alive(pid: int, start: str | None) -> bool:
    """Whether process `pid` runs on this host and is the one that started at `start` (not a reused pid)."""
    if os.name == "nt":            # os.kill(pid, 0) would end the process there: assume it is alive
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        if state in ("Z", "X"):
            return False
    except OSError:
        pass
    now = _proc_start(pid)
    return start is None or now is None or now == start


class FolderLock:
    """The lock file of an output folder, held by this process until `release()`."""

    def __init__(self, path: Path, info: dict):
        self.path, self.info = path, info

    @classmethod
    def acquire(cls, path: Path) -> "FolderLock":
        """Create the lock file atomically (written in full, then hard-linked into place); a stale lock of a
        dead process on this host is replaced. SweepError naming the owner when a live process holds it."""
        info = {"pid": os.getpid(), "host": socket.gethostname(), "start": _proc_start(os.getpid()),
                "since": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "command": " ".join(sys.argv)[:300]}
        for _ in range(3):
            if cls._create(path, info):
                return cls(path, info)
            owner = cls._owner(path)
            if owner is None:
                continue                          # vanished (released) between our attempts: try again
            if owner.get("host") == info["host"] and isinstance(owner.get("pid"), int) \
                    and not _alive(owner["pid"], owner.get("start")):
                stale = path.with_name(f"{path.name}.stale-{os.getpid()}")
                try:
                    os.replace(path, stale)
                    os.unlink(stale)
                except OSError:
                    pass
                continue
            who = (f"process {owner.get('pid')} on {owner.get('host')} (since {owner.get('since')})"
                   if owner else "an unreadable lock file")
            raise SweepError(f"{path.parent}: another sweep is writing this folder: {who} holds {path}; wait for "
                             f"it to finish or choose another --out (if no such process runs, delete {path})")
        raise SweepError(f"{path}: cannot take the lock (it keeps changing); is another sweep starting here?")

    @staticmethod
    def _create(path: Path, info: dict) -> bool:
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(info))
        try:
            os.link(tmp, path)
            return True
        except FileExistsError:
            return False
        except OSError:                           # no hard links on this file system: exclusive create
            try:
                fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                return False
            with os.fdopen(fd, "w") as f:
                f.write(json.dumps(info))
            return True
        finally:
            tmp.unlink(missing_ok=True)

    @staticmethod
    def _owner(path: Path) -> dict | None:
        try:
            return dict(json.loads(path.read_text()))
        except FileNotFoundError:
            return None
        except (OSError, ValueError, TypeError):
            return {}

    def release(self) -> None:
        """Remove the lock file if it is still ours."""
        if self._owner(self.path) == self.info:
            self.path.unlink(missing_ok=True)


class OutputFolder:
    """An output folder held by this sweep (see the module docstring); a context manager that releases the lock."""

    def __init__(self, path: Path, lock: FolderLock, manifest: dict, created: bool = False):
        self.path, self.lock, self.manifest, self.created = path, lock, manifest, created

    def record(self, *names) -> None:
        """Add files (paths relative to the folder) to the manifest, and save it, before they are written."""
        files = self.manifest.setdefault("files", [])
        new = [str(n) for n in names if str(n) not in files]
        if new or not (self.path / MANIFEST_FILE).exists():
            files.extend(new)
            self.save()

    def save(self) -> None:
        tmp = self.path / f".{MANIFEST_FILE}.tmp"
        tmp.write_text(json.dumps(self.manifest, indent=1))
        os.replace(tmp, self.path / MANIFEST_FILE)

    def release(self) -> None:
        """Remove the lock; a folder this sweep created and left empty (nothing ran) goes too."""
        self.lock.release()
        if self.created and self.path.is_dir() and not any(self.path.iterdir()):
            self.path.rmdir()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()
        return False


def read_manifest(folder: Path) -> dict | None:
    """The folder's sweep manifest, None without one; SweepError if it cannot be read."""
    p = folder / MANIFEST_FILE
    if not p.exists():
        return None
    try:
        manifest = json.loads(p.read_text())
        if not isinstance(manifest, dict) or not isinstance(manifest.get("files", []), list):
            raise ValueError("not a sweep manifest")
    except (OSError, ValueError) as exc:
        raise SweepError(f"{p}: cannot be read ({exc}); this folder cannot be resumed or replaced safely, "
                         f"choose another --out") from None
    return manifest


def prepare_out(out, sweep=None, resume: bool = False, force: bool = False, will_write=()) -> OutputFolder:
    """Take an output folder for a sweep: create it if needed, check it is writable, lock it, and apply the
    resume / force rules (module docstring). Nothing is removed unless force, and then only the manifest's files.

    Parameters
    ----------
    out : the folder.
    sweep : the Sweep to run (its identity is compared on resume and stored in a new manifest).
    resume, force : keep the folder's rows and continue / remove the files a sweep wrote there and start again.
    will_write : relative paths the sweep will write; one that exists and is not in the manifest is refused.

    Returns
    -------
    OutputFolder : locked; release it (or use it as a context manager) when done.
    """
    out = Path(out)
    if resume and force:
        raise SweepError("--resume and --force contradict each other: --resume keeps the folder's results, "
                         "--force removes them; give one")
    if out.exists() and not out.is_dir():
        raise SweepError(f"{out}: --out must be a folder, and this is a file")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"--out {out}: cannot create the folder ({exc.strerror or exc})") from None
    check_writable(out)
    lock = FolderLock.acquire(out / LOCK_FILE)
    try:
        folder = _claim(out, sweep, resume, force, will_write)
        folder.lock, folder.created = lock, created
        return folder                              # the manifest is saved with the first file recorded
    except BaseException:
        lock.release()
        if created and not any(out.iterdir()):
            out.rmdir()
        raise


def _claim(out: Path, sweep, resume: bool, force: bool, will_write) -> OutputFolder:
    manifest = read_manifest(out)
    present = [p for p in out.iterdir() if p.name != LOCK_FILE]
    identity = dict(sweep.identity) if sweep is not None else {}
    if resume and manifest is not None and sweep is not None and manifest.get("identity") != identity:
        diff = identity_differences(identity, manifest.get("identity") or {})
        raise SweepError(f"{out}: --resume: this folder holds another sweep ({manifest.get('sweep')!r}, "
                         f"{manifest.get('source')}); refusing to mix their results. Keys that differ: "
                         + "; ".join(diff) + ". Choose another --out for this sweep")
    if resume and manifest is None and present:
        raise SweepError(f"{out}: --resume: this folder was not written by a sweep (it has no {MANIFEST_FILE}); "
                         f"nothing in it was changed. Choose another --out")
    if not resume and present and not force:
        raise SweepError(f"{out}: --out is not empty; add --resume to continue that sweep, or --force to "
                         f"replace its results (or choose an empty folder)")
    mine = set(manifest.get("files", [])) if manifest else set()
    foreign = [n for n in will_write if (out / n).exists() and str(n) not in mine]
    if foreign:                                    # checked before --force removes anything
        raise SweepError(f"{out}: refusing to overwrite {', '.join(str(out / n) for n in foreign[:5])}: "
                         f"not written by this sweep (not in {MANIFEST_FILE}); move it away or choose another "
                         f"--out (--force removes only the files a sweep wrote)")
    if force and manifest is not None:
        _remove_listed(out, manifest)
        manifest = None
    if manifest is None:
        manifest = {"format": MANIFEST_FORMAT, "sweep": getattr(sweep, "name", None),
                    "source": getattr(sweep, "path", None), "identity": identity, "files": []}
    return OutputFolder(out, None, manifest)


def _remove_listed(out: Path, manifest: dict) -> None:
    """Remove the files a manifest lists (inside `out` only), the folders they were in once empty, and the
    manifest itself."""
    root = out.resolve()
    dirs = set()
    for name in manifest.get("files", []):
        p = (out / name)
        try:
            p.resolve().relative_to(root)
        except ValueError:
            continue                               # never outside the folder
        if p.is_file() or p.is_symlink():
            p.unlink()
        parent = p.parent
        while parent.resolve() != root and root in parent.resolve().parents:
            dirs.add(parent)
            parent = parent.parent
    for d in sorted(dirs, key=lambda d: len(d.parts), reverse=True):
        if d.is_dir() and not any(d.iterdir()):
            d.rmdir()
    (out / MANIFEST_FILE).unlink(missing_ok=True)
