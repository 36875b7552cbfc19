"""The base layer: what every other layer may use (see the package docstring)."""
