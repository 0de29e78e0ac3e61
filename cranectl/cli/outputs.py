"""Files of one command-line run, held in memory and published together at the end.

Nothing is written until :meth:`Outputs.commit`, so a run that fails or is interrupted
leaves the output folder as it was (:data:`cranectl.io.INTERRUPTS` refuses a commit after
a Ctrl-C); each file is renamed into place atomically (:mod:`cranectl.io`).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .. import errors
from ..io import INTERRUPTS, atomic_write_bytes, json_text


class Outputs:
    """Files of one run, held in memory and published together at the end.

    Nothing is written until :meth:`commit`, so a run that fails or is interrupted leaves
    the output folder as it was; each file is then renamed into place atomically.
    """

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.files: dict[str, bytes] = {}
        self._check_folder()

    def _check_folder(self) -> None:
        """Refuse, before any work, a folder that is a file or cannot be created or written:
        a probe folder is made (and removed) in its nearest existing ancestor."""
        if self.folder.exists() and not self.folder.is_dir():
            raise errors.ProblemError("--out", f"{self.folder} exists and is not a folder")
        ancestor = self.folder.absolute()
        while not ancestor.exists():
            ancestor = ancestor.parent
        if not ancestor.is_dir():
            raise errors.ProblemError("--out", f"{self.folder}: {ancestor} is not a folder")
        try:
            os.rmdir(tempfile.mkdtemp(prefix=".cranectl-probe-", dir=ancestor))
        except OSError as exc:
            raise errors.ProblemError(
                "--out", f"{self.folder}: cannot write in {ancestor} ({exc.strerror})"
            ) from None

    def bytes(self, name: str, data: bytes) -> None:
        self.files[name] = data

    def text(self, name: str, text: str) -> None:
        self.bytes(name, text.encode("utf-8"))

    def json(self, name: str, data: object) -> None:
        self.text(name, json_text(data))

    def figures(self, figures: dict) -> None:
        from ..analysis.plots import render_png

        for name, fig in figures.items():
            self.bytes(f"{name}.png", render_png(fig))

    def commit(self) -> list[Path]:
        self._check_folder()
        # After a Ctrl-C nothing is published, even if CasADi swallowed the interrupt.
        with INTERRUPTS.publishing():
            try:
                return [atomic_write_bytes(self.folder / n, d) for n, d in self.files.items()]
            except OSError as exc:  # e.g. the disk filled up since the start
                raise errors.ProblemError(
                    "--out", f"{self.folder} cannot be written: {exc.strerror} ({exc.filename})"
                ) from None
