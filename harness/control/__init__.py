"""The control law: serpenoid, windows, shape-based and directional compliance, as a pure numpy step."""
