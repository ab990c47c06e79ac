"""Small helpers shared by the GUI tests."""

from __future__ import annotations

from PySide6.QtWidgets import QComboBox


def choose(field: QComboBox, key: str) -> None:
    """Pick ``key`` in a choice field as a user does (the ``activated`` path)."""
    i = field.findData(key)
    assert i >= 0, key
    field.setCurrentIndex(i)
    field.activated.emit(i)
