"""The application's tabs, in the order the window shows them."""

from __future__ import annotations

from collections.abc import Callable

from lagesh.gui.tabs.base import AnalysisTab, Tab, TabContext
from lagesh.gui.tabs.controller import OneDofControllerTab, TwoDofControllerTab
from lagesh.gui.tabs.parameters import ParametersTab
from lagesh.gui.tabs.stability import StabilityTab
from lagesh.gui.tabs.stable_region import StableRegionTab

#: What the main window builds: each entry makes one tab from the shared context.
DEFAULT_TABS: tuple[Callable[[TabContext], Tab], ...] = (
    ParametersTab,
    StableRegionTab,
    StabilityTab,
    OneDofControllerTab,
    TwoDofControllerTab,
)

__all__ = [
    "DEFAULT_TABS", "AnalysisTab", "OneDofControllerTab", "ParametersTab", "StabilityTab",
    "StableRegionTab", "Tab", "TabContext", "TwoDofControllerTab",
]
