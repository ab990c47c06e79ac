"""Recently opened files: a list kept in QSettings, and the menu that offers it."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from PySide6.QtCore import QSettings
from PySide6.QtWidgets import QMenu

#: The most paths a list keeps.
MAX_RECENT = 8


class RecentList:
    """The paths last opened of one kind (projects, model files), newest first, under
    ``key`` in QSettings; ``menu`` offers them (``open_one(path)``) and a "Clear list"."""

    def __init__(self, key: str, menu: QMenu, open_one: Callable[[str], Any]) -> None:
        self.key = key
        self.menu = menu
        self._open_one = open_one
        self.rebuild()

    def paths(self) -> list[str]:
        value = QSettings().value(self.key, [])
        if isinstance(value, str):
            value = [value]
        return [str(v) for v in (value or [])]

    def set(self, paths: list[str]) -> None:
        QSettings().setValue(self.key, paths[:MAX_RECENT])
        self.rebuild()

    def add(self, path: Path) -> None:
        """``path`` first (and only once)."""
        p = str(path.resolve())
        self.set([p] + [r for r in self.paths() if r != p])

    def forget_missing(self, path: Path | None) -> None:
        """Drop ``path`` from the list if it no longer exists (it could not be opened)."""
        if path is not None and not path.exists() and str(path.resolve()) in self.paths():
            self.set([r for r in self.paths() if r != str(path.resolve())])

    def rebuild(self) -> None:
        menu, recent = self.menu, self.paths()
        menu.clear()
        for i, p in enumerate(recent, start=1):
            a = menu.addAction(f"&{i} {Path(p).name}")
            a.setToolTip(p)
            a.setStatusTip(p)
            a.triggered.connect(lambda _checked=False, p=p: self._open_one(p))
        if recent:
            menu.addSeparator()
        clear_action = menu.addAction("Clear list")
        clear_action.setEnabled(bool(recent))
        clear_action.triggered.connect(lambda: self.set([]))
