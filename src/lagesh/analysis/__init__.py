"""Pure analysis: stability, maps, simulation and control (no Qt, no pyplot)."""
