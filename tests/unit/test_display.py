"""`lagesh` checks the display and Qt's platform libraries before Qt can abort the process."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from lagesh.cli.display import NO_DISPLAY, XCB_LIBRARIES, display_problem


def everything_loads(_name: str) -> bool:
    return True


def answers(_display: str) -> bool:
    return True


def test_no_display_is_one_line_pointing_to_the_cli_and_offscreen():
    problem = display_problem({}, "linux", everything_loads, answers)
    assert problem == NO_DISPLAY
    assert "lagesh --help" in problem and "QT_QPA_PLATFORM=offscreen" in problem


@pytest.mark.parametrize("platform", ["offscreen", "minimal", "offscreen:size=100x100"])
def test_headless_platforms_need_nothing(platform):
    assert display_problem({"QT_QPA_PLATFORM": platform}, "linux", lambda _n: False,
                           lambda _d: False) is None


def test_a_missing_library_is_named_with_its_package():
    missing = {"libxcb-cursor.so.0", "libxcb-icccm.so.4"}
    problem = display_problem({"DISPLAY": ":0"}, "linux", lambda n: n not in missing, answers)
    assert problem is not None and "\n" not in problem
    assert "libxcb-cursor.so.0, libxcb-icccm.so.4" in problem
    assert "sudo apt-get install libxcb-cursor0 libxcb-icccm4" in problem


def test_every_library_has_a_package():
    assert all(pkg and so.startswith("lib") for so, pkg in XCB_LIBRARIES.items())


def test_an_x_server_that_does_not_answer_is_reported():
    problem = display_problem({"DISPLAY": ":42"}, "linux", everything_loads, lambda _d: False)
    assert problem is not None and "DISPLAY=:42" in problem


def test_wayland_only_session_checks_the_wayland_libraries():
    env = {"WAYLAND_DISPLAY": "wayland-0"}
    assert display_problem(env, "linux", everything_loads, lambda _d: False) is None
    problem = display_problem(env, "linux", lambda n: n != "libwayland-client.so.0", answers)
    assert problem is not None and "libwayland-client0" in problem


def test_a_ready_display_passes_and_other_systems_are_not_checked():
    assert display_problem({"DISPLAY": ":0"}, "linux", everything_loads, answers) is None
    assert display_problem({}, "darwin", lambda _n: False, lambda _d: False) is None


def test_lagesh_without_a_display_exits_2_with_one_line():
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    proc = subprocess.run([sys.executable, "-m", "lagesh"], env=env, capture_output=True,
                          text=True, timeout=60, check=False)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "no display" in proc.stderr
