"""Files the platform writes and checks: the names of a run folder's files (the layout that
readers at every level recognise a run folder by; :mod:`study.run.folder` works with them),
writes that a crash cannot leave half done, and the digests that tie a run to the files it read
(a population, people's logs, the protocol)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["LOCK_FILE", "REPLACED_FOLDER", "PROTOCOL_FILE", "PLAN_FILE", "MANIFEST_FILE",
           "TRIALS_FILE", "atomic_write", "file_sha256"]

LOCK_FILE = ".lock"
"""The file whose exclusive OS lock the writing process holds (its pid inside)."""
REPLACED_FOLDER = ".replaced"
"""Where ``--force`` moves the old run until the new one has started writing."""
PROTOCOL_FILE = "protocol.yaml"
"""Exact copy of the protocol the run started with."""
PLAN_FILE = "plan.csv"
"""The whole schedule (:func:`study.protocol.plan.plan_csv`)."""
MANIFEST_FILE = "manifest.json"
"""Versions, protocol sha256, seed, wall-clock times and status of the run."""
TRIALS_FILE = "trials.csv"
"""One row per finished trial, columns :func:`study.run.folder.trial_columns`."""


def file_sha256(path: Path) -> str:
    """The sha256 of a file's bytes (hex), read in blocks: what a run's manifest records of
    each file its protocol reads beside itself."""
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a synced temporary file and a rename (a crash leaves
    the old file or the new one, never half of one)."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:  # a full disk, a kill: no temporary file is left behind
        tmp.unlink(missing_ok=True)
        raise
