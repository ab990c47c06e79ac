"""LaGeSh: landing-gear shimmy analysis (stability maps, simulation, control)."""

from __future__ import annotations

__version__ = "0.1.0"
