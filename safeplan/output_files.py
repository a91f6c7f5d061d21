"""Output folders of `safeplan run`, `demo` and `compare`, that never clobber a user's files.

A file is overwritten only if safeplan wrote it itself into that folder and it is unchanged since (the folder
keeps a list with checksums, `.safeplan-files.json`), or with force. The folder must be writable: that is
checked when the files are claimed, before any simulation runs.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from .errors import SafeplanError
from .sweep import SweepError, check_writable

MANIFEST = ".safeplan-files.json"


class CLIError(SafeplanError):
    """A problem the command line reports in one line (exit status 2)."""


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class OutputDir:
    """A folder safeplan writes named files into. `claim(names)` refuses (CLIError) if one of them exists and was
    not written by safeplan into this folder or was changed since, unless force; `record(path)` notes a written
    file in the folder's manifest."""

    def __init__(self, path, force: bool = False):
        self.path = Path(path)
        self.force = force
        self.manifest_path = self.path / MANIFEST
        self.manifest = {}
        if self.path.exists() and not self.path.is_dir():
            raise CLIError(f"--out {self.path} exists and is not a folder")
        if self.manifest_path.is_file():
            try:
                self.manifest = dict(json.loads(self.manifest_path.read_text()))
            except (ValueError, TypeError):
                self.manifest = {}

    def claim(self, names) -> None:
        clash = []
        for n in names:
            p = self.path / n
            if p.exists() and not self.force:
                if self.manifest.get(n) != (_sha(p) if p.is_file() else None):
                    clash.append(str(p))
        if clash:
            raise CLIError("refusing to overwrite files that safeplan did not write here (or that changed since): "
                           + ", ".join(clash) + "; pass --force to overwrite them, or choose another --out")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            check_writable(self.path)
        except OSError as exc:
            raise CLIError(f"--out {self.path}: cannot create the folder ({exc.strerror or exc})") from None
        except SweepError as exc:
            raise CLIError(str(exc)) from None
        for n in names:
            p = self.path / n
            if p.exists() and not os.access(p, os.W_OK):
                raise CLIError(f"--out {self.path}: {p} cannot be overwritten (no write permission)")

    def file(self, name: str) -> Path:
        return self.path / name

    def record(self, *paths) -> None:
        for p in paths:
            p = Path(p)
            self.manifest[p.name] = _sha(p)
        self.manifest_path.write_text(json.dumps(self.manifest, indent=1, sort_keys=True))
