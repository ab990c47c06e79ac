"""The application's tabs, in the order the window shows them."""

from __future__ import annotations

from collections.abc import Callable

from lagesh.gui.tabs.base import AnalysisTab, Tab, TabContext
from lagesh.gui.tabs.bifurcation import BifurcationTab
from lagesh.gui.tabs.controller import OneDofControllerTab, TwoDofControllerTab
from lagesh.gui.tabs.parameters import ParametersTab
from lagesh.gui.tabs.stability import StabilityTab
from lagesh.gui.tabs.stable_region import StableRegionTab
from lagesh.gui.tabs.study import StudyTab
from lagesh.gui.tabs.test_data import TestDataTab
from lagesh.gui.tabs.uncertainty import UncertaintyTab

#: What the main window builds: each entry makes one tab from the shared context.
DEFAULT_TABS: tuple[Callable[[TabContext], Tab], ...] = (
    ParametersTab,
    StableRegionTab,
    StabilityTab,
    OneDofControllerTab,
    TwoDofControllerTab,
    # Beyond the thesis (issue 4), after the thesis's five.
    StudyTab,
    BifurcationTab,
    UncertaintyTab,  # (issue 13)
    TestDataTab,  # parameters refined from tests (issue 22)
)

__all__ = [
    "DEFAULT_TABS", "AnalysisTab", "BifurcationTab", "OneDofControllerTab", "ParametersTab",
    "StabilityTab", "StableRegionTab", "StudyTab", "Tab", "TabContext", "TestDataTab",
    "TwoDofControllerTab", "UncertaintyTab",
]
