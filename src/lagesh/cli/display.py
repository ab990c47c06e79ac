"""Can the desktop window open here? Checked before Qt is loaded.

Qt's X11 ("xcb") platform plugin aborts the whole process (SIGABRT) when the
display is missing or one of the system libraries it loads is absent, with a
message that blames the application ("Reinstalling the application may fix
this problem"). :func:`display_problem` finds those cases first, from the
environment and by loading the libraries the plugin needs, so that
``lagesh`` can say in one line what is missing and how to get it.

Pure standard library: importing this module loads no Qt.
"""

from __future__ import annotations

import ctypes
import sys
from collections.abc import Callable, Mapping

#: The shared libraries Qt 6's xcb platform plugin loads, with the Debian/Ubuntu
#: package that provides each (read off ``ldd`` of PySide6 6.12's libqxcb.so and
#: libQt6XcbQpa.so).
XCB_LIBRARIES: dict[str, str] = {
    "libxcb.so.1": "libxcb1",
    "libX11.so.6": "libx11-6",
    "libX11-xcb.so.1": "libx11-xcb1",
    "libxcb-cursor.so.0": "libxcb-cursor0",
    "libxcb-icccm.so.4": "libxcb-icccm4",
    "libxcb-image.so.0": "libxcb-image0",
    "libxcb-keysyms.so.1": "libxcb-keysyms1",
    "libxcb-randr.so.0": "libxcb-randr0",
    "libxcb-render.so.0": "libxcb-render0",
    "libxcb-render-util.so.0": "libxcb-render-util0",
    "libxcb-shape.so.0": "libxcb-shape0",
    "libxcb-shm.so.0": "libxcb-shm0",
    "libxcb-sync.so.1": "libxcb-sync1",
    "libxcb-util.so.1": "libxcb-util1",
    "libxcb-xfixes.so.0": "libxcb-xfixes0",
    "libxcb-xkb.so.1": "libxcb-xkb1",
    "libxkbcommon.so.0": "libxkbcommon0",
    "libxkbcommon-x11.so.0": "libxkbcommon-x11-0",
    "libfontconfig.so.1": "libfontconfig1",
    "libEGL.so.1": "libegl1",
    "libGL.so.1": "libgl1",
    "libdbus-1.so.3": "libdbus-1-3",
}
#: The same for the Wayland plugin.
WAYLAND_LIBRARIES: dict[str, str] = {
    "libwayland-client.so.0": "libwayland-client0",
    "libwayland-cursor.so.0": "libwayland-cursor0",
    "libxkbcommon.so.0": "libxkbcommon0",
    "libfontconfig.so.1": "libfontconfig1",
    "libEGL.so.1": "libegl1",
}
#: Platforms that need no display and no system libraries beyond Qt's own.
HEADLESS_PLATFORMS = ("offscreen", "minimal", "vnc")
NO_DISPLAY = ("no display to open the window on (neither DISPLAY nor WAYLAND_DISPLAY is set); "
              "use the command line instead (lagesh --help), or run the window offscreen "
              "with QT_QPA_PLATFORM=offscreen")


def _loads(name: str) -> bool:
    try:
        ctypes.CDLL(name)
    except OSError:
        return False
    return True


def _missing(libraries: Mapping[str, str], loads: Callable[[str], bool]) -> str | None:
    absent = [(so, pkg) for so, pkg in libraries.items() if not loads(so)]
    if not absent:
        return None
    sonames = ", ".join(so for so, _ in absent)
    packages = " ".join(dict.fromkeys(pkg for _, pkg in absent))
    it = "it" if len(absent) == 1 else "them"
    return (f"the window cannot open: Qt's platform plugin needs {sonames}, which this system "
            f"lacks; install {it} with: sudo apt-get install {packages} "
            f"(Debian/Ubuntu), or use the command line (lagesh --help)")


def _x_server_answers(display: str) -> bool:
    """Whether an X server accepts a connection on ``display`` (through libxcb, as Qt does)."""
    try:
        xcb = ctypes.CDLL("libxcb.so.1")
    except OSError:
        return False
    xcb.xcb_connect.restype = ctypes.c_void_p
    xcb.xcb_connect.argtypes = [ctypes.c_char_p, ctypes.c_void_p]
    xcb.xcb_connection_has_error.argtypes = [ctypes.c_void_p]
    xcb.xcb_disconnect.argtypes = [ctypes.c_void_p]
    conn = xcb.xcb_connect(display.encode(), None)
    try:
        return bool(conn) and xcb.xcb_connection_has_error(conn) == 0
    finally:
        if conn:
            xcb.xcb_disconnect(conn)


def display_problem(env: Mapping[str, str], platform: str = sys.platform,
                    loads: Callable[[str], bool] = _loads,
                    x_server_answers: Callable[[str], bool] = _x_server_answers) -> str | None:
    """Why the window cannot open here (one line), or ``None`` if it can.

    Parameters
    ----------
    env
        The environment (``os.environ``): ``QT_QPA_PLATFORM``, ``DISPLAY``,
        ``WAYLAND_DISPLAY``.
    platform
        ``sys.platform``; only Linux is checked (elsewhere Qt brings what it needs).
    loads
        Loads one shared library by soname, True if it loaded (a stand-in in tests).
    x_server_answers
        Whether the X server on a display accepts a connection (a stand-in in tests).
    """
    if not platform.startswith("linux"):
        return None
    chosen = env.get("QT_QPA_PLATFORM", "").split(":")[0].strip().lower()
    if chosen in HEADLESS_PLATFORMS:
        return None
    if chosen and chosen not in ("xcb", "wayland"):
        return None  # eglfs, linuxfb, …: the user chose a special platform knowingly
    x11, wayland = bool(env.get("DISPLAY")), bool(env.get("WAYLAND_DISPLAY"))
    if chosen == "wayland" or (not chosen and wayland and not x11):
        return NO_DISPLAY if not wayland else _missing(WAYLAND_LIBRARIES, loads)
    if not x11:
        return NO_DISPLAY
    missing = _missing(XCB_LIBRARIES, loads)
    if missing:
        return missing
    if not x_server_answers(env["DISPLAY"]):
        return (f"no X server answers on DISPLAY={env['DISPLAY']}; start one (or fix DISPLAY), "
                "use the command line (lagesh --help), or run the window offscreen with "
                "QT_QPA_PLATFORM=offscreen")
    return None
