"""The world kinds, one module each; every module here is imported by `harness.worlds.kind`."""
