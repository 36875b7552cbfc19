"""What a plug-in controller costs per control step against the compiled paper controllers;
writes benchmarks/plugin_results.md (which `bench.py` carries into RESULTS.md as figure 6).

    python benchmarks/plugin_bench.py

The trial loop calls one function per control step: for NC, NDC, PDC and DS the compiled
`kernel.step` (kinematics, sensor, log row, law, slew limit in one compiled call); for a plug-in
`trial.plugin_step` (the compiled `kernel.sense`, the plug-in's Python `step`, the compiled slew
limit). Both are timed here on the same inputs (a 16-module robot's readings, the default
pile's config), back to back, CALLS calls each, best of ROUNDS; the plug-in is the README's
`Wiggle` (numpy, a few array operations). The physics of a control step on the default pile
costs about 4.4 ms (RESULTS.md, figure 1), so the difference is set against that.
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from harness.config.load import load_experiment  # noqa: E402
from harness.control.build import controller_params  # noqa: E402
from harness.control.law import Law  # noqa: E402
from harness.robot.sensing import TorqueSensor  # noqa: E402
from harness.control.plugins import robot_of  # noqa: E402
from harness.sim import kernel  # noqa: E402
from harness.sim.trial import plugin_step  # noqa: E402

CALLS = 20_000
ROUNDS = 5
PHYSICS_US = 4452.0
"""Raw PyBullet work per control step on the default pile [us] (RESULTS.md, figure 1)."""
OUT = Path(__file__).resolve().parent / "plugin_results.md"


def readme_wiggle() -> type:
    section = (ROOT / "README.md").read_text(encoding="utf-8").split("## Your own controller", 1)[1]
    namespace: dict = {}
    exec(re.search(r"```python\n(.*?)```", section, re.S).group(1), namespace)  # noqa: S102 (the README's own code)
    return namespace["Wiggle"]


def timed(step, args: tuple, log_rows: int) -> float:
    """Best of ROUNDS: microseconds per call."""
    best = float("inf")
    for _ in range(ROUNDS):
        t0 = time.perf_counter()
        for k in range(CALLS):
            step(k % log_rows, k / 60, k / 60, *args)
        best = min(best, (time.perf_counter() - t0) / CALLS * 1e6)
    return best


def main() -> int:
    cfg = load_experiment(ROOT / "configs" / "rock_pile.yaml")
    dt = 1.0 / cfg.trial.control_rate_hz
    n = cfg.snake.modules
    rng = np.random.default_rng(0)
    reading = np.concatenate([[0, 0, 0.03, 0, 0, 0, 1], np.zeros(6), rng.normal(0, 0.3, n), rng.normal(0, 1, n), rng.normal(0, 1, n)])
    params = controller_params(cfg.snake, cfg.controller, "NC", dt)
    law = Law.of(params)
    sensor = TorqueSensor(noise_std=0.0, bias=np.zeros(n), alpha=0.5, rng=rng, estimate=np.zeros(n), primed=True)
    rows = 64

    def arguments():
        return (reading, np.zeros(n), *kernel.records(cfg.snake, dt, sensor, law.record, law.init().planes, np.zeros(n), rows))

    compiled = timed(kernel.step, arguments(), rows)
    plugin = plugin_step(readme_wiggle()(cfg, robot_of(cfg.snake, dt)), n)
    python = timed(plugin, arguments(), rows)
    extra = python - compiled
    text = "\n".join([
        "## 6. A plug-in controller against the compiled law",
        "",
        f"Written by `benchmarks/plugin_bench.py` ({CALLS} calls, best of {ROUNDS}, on {time.strftime('%Y-%m-%d')}): the trial loop's "
        "call per control step, for the paper's controllers (`kernel.step`, compiled) and for a plug-in (`trial.plugin_step`: "
        "the compiled sensing and log row, the plug-in's Python `step`, the compiled slew limit), on the same inputs; the "
        "plug-in is the README's `Wiggle`.",
        "",
        "| per control step | us |",
        "| --- | ---: |",
        f"| NC, compiled (`kernel.step`) | {compiled:.1f} |",
        f"| README `Wiggle` plug-in (`plugin_step`) | {python:.1f} |",
        f"| difference | {extra:+.1f} |",
        f"| raw PyBullet work of a control step on the default pile (figure 1) | {PHYSICS_US:.0f} |",
        "",
        f"Warm, back to back, a plug-in like this one costs {extra:.0f} us more per control step, "
        f"{100 * extra / (PHYSICS_US + compiled):.1f} % of a default-pile control step. In a trial the physics between two "
        "steps leaves the caches cold and every Python or numpy call costs several times its warm cost (`harness/sim/kernel.py`); "
        f"at five times, about {500 * extra / (PHYSICS_US + compiled):.0f} %. A plug-in's own arithmetic adds to that.",
        "",
    ])  # fmt: skip
    OUT.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
