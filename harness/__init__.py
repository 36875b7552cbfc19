"""harness: a PyBullet harness for directional compliance in snake robots (Wang et al., ACC 2020)."""

__version__ = "0.1.0"
