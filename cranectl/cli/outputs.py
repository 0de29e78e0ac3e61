"""Files of one command-line run, held in memory and published together at the end.

Nothing is written until :meth:`Outputs.commit`, so a run that fails or is interrupted
leaves the output folder as it was (:data:`cranectl.io.INTERRUPTS` refuses a commit after
a Ctrl-C); each file is renamed into place atomically (:mod:`cranectl.io`).
"""

from __future__ import annotations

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
        if self.folder.exists() and not self.folder.is_dir():
            raise errors.ProblemError("--out", f"{self.folder} exists and is not a folder")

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
            return [atomic_write_bytes(self.folder / n, data) for n, data in self.files.items()]
