"""The bistable-region search's defaults, light on purpose (no numpy, no scipy).

``lagesh map --help`` and the GUI state them without importing the search
itself (:mod:`lagesh.analysis.dynamics.bistable`), which uses these values.
"""

#: Lines of limit-cycle continuation along y (values of x) a bistable region is found from.
BISTABLE_LINES = 11
#: Fewest and most lines allowed.
MIN_BISTABLE_LINES = 2
MAX_BISTABLE_LINES = 201
