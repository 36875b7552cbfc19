"""Names every layer shares, each listed once: controllers, window modes, planes.

- Controllers (the paper's section V), in the order of its Fig. 5: NC (no compliance filter),
  NDC (amplitude may only shrink), PDC (amplitude may only grow), DS (the switching dynamical
  system of eq. 11, which picks NC, PDC or NDC per window from its absition).
- Window modes, by code (what a window's filter is at one instant): 0 NC, 1 PDC, 2 NDC; -1 marks an
  empty window slot in recorded mode arrays.
- Planes: the lateral (planar) wave and the dorsal (pitch) wave, each with its own windows.
"""

from __future__ import annotations

from typing import Literal

CONTROLLERS = ("NC", "NDC", "PDC", "DS")
ControllerName = Literal["NC", "NDC", "PDC", "DS"]

MODE_NC, MODE_PDC, MODE_NDC = 0, 1, 2
MODE_NAMES = ("NC", "PDC", "NDC")
"""Mode names indexed by mode code."""
EMPTY_SLOT = -1

PLANES = ("lateral", "dorsal")
