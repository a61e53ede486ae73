"""The shipped protocols' runs the ledger's measures read: run once per ledger, or found
finished in a folder the user keeps them in."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from study.errors import RunFolderError, StudyError
from study.files import MANIFEST_FILE

__all__ = ["ShippedRuns"]


class ShippedRuns:
    """Run folders of the shipped protocols, each run when a measure first needs it.

    Parameters
    ----------
    protocols : path
        The folder of the shipped protocols (``protocols/`` of the repository).
    keep : path, optional
        A folder to keep the runs in (``keep/NAME`` for ``protocols/NAME.yaml``): a finished
        run of the same protocol file found there is used again, one of another protocol or an
        unfinished one is refused (never replaced). Without it the runs go into a temporary
        folder removed by :meth:`close`.
    jobs : int
        Worker processes of each run (its results do not depend on it).
    """

    def __init__(self, protocols: str | Path, keep: str | Path | None = None,
                 jobs: int = 1) -> None:
        self.protocols = Path(protocols)
        if not self.protocols.is_dir():
            raise StudyError(f"{self.protocols}: no such folder of protocols (the ledger runs "
                             "the shipped protocols: give --protocols DIR, the repository's "
                             "protocols/)")
        self._temporary = None if keep is not None else tempfile.TemporaryDirectory(
            prefix="study-fidelity-")
        self.base = Path(keep) if keep is not None else Path(self._temporary.name)
        self.jobs = jobs
        self._folders: dict[str, Path] = {}

    def folder(self, name: str) -> Path:
        """The finished run of ``protocols/NAME.yaml``: found in the kept folder, or run now.

        Raises
        ------
        StudyError
            If the protocol does not exist.
        RunFolderError
            If the kept folder holds another protocol's run, or an unfinished one, there.
        """
        if name in self._folders:
            return self._folders[name]
        from study.protocol import load_protocol, make_plan
        from study.run.runner import run_study

        path = self.protocols / f"{name}.yaml"
        if not path.is_file():
            raise StudyError(f"{path}: no such protocol (the ledger names protocols/{name}.yaml)")
        protocol = load_protocol(path)
        out = self.base / name
        manifest = out / MANIFEST_FILE
        if manifest.is_file():
            try:
                record = json.loads(manifest.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                record = {}
            if (record.get("protocol_sha256") != protocol.sha256
                    or record.get("status") != "complete" or record.get("overrides")):
                raise RunFolderError(f"{out}: holds a run that is not a finished run of {path} "
                                     "as shipped; move it away or keep the runs elsewhere")
        elif out.exists() and any(out.iterdir()):
            raise RunFolderError(f"{out}: not a run folder, and not empty; move it away or keep "
                                 "the runs elsewhere")
        else:
            run_study(protocol, make_plan(protocol), out, jobs=self.jobs)
        self._folders[name] = out
        return out

    def close(self) -> None:
        """Remove the temporary runs (kept ones stay)."""
        if self._temporary is not None:
            self._temporary.cleanup()
