"""Command-line interface (``synagent``)."""
