"""PySide6 desktop shell over the LaGeSh core."""
