"""The ``lagesh`` command line: headless access to the same core as the GUI."""
