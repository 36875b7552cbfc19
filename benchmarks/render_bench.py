"""Cost of one 320x240 video frame on the default rock pile: TinyRenderer against the OpenGL
renderer (`harness.experiment.glrender`, moderngl on a headless EGL context).

    python benchmarks/render_bench.py                      # 30 frames per round, 3 rounds
    python benchmarks/render_bench.py --frames 60 --rounds 5 --threads 0 1 2
    python benchmarks/render_bench.py --cache-dir /tmp/gl-cache   # reuse a built world

Scene: the pile of `configs/rock_pile.yaml` (3150 rocks; its first build settles for several
minutes, later runs load it from the world cache, by default $HARNESS_CACHE_DIR), the snake laid
straight at the pile's centre and settled for one simulated second, seen by the default
follow camera (`FollowCamera`, the same view and projection matrices for both renderers).
For the OpenGL renderer the camera's target walks `--step-m` (default 1 cm) from each frame to
the next, back and forth: it keeps its choice of triangles while the camera stays within a few
cm, and a still camera would never make it choose again. TinyRenderer keeps the first view.

Timed per frame: TinyRenderer = `FrameRenderer.render` (getCameraImage + BGR conversion);
OpenGL = `Snake.link_poses()` + `GLRenderer.render` (snake upload, draw, read-back). Each
llvmpipe thread count runs in its own process (Mesa reads `LP_NUM_THREADS` once per process),
which loads the recipe from the cache and uploads the pile once before timing. Rounds rotate
through the renderers so that load from other processes spreads over all of them; the figure
is the median frame time over all rounds, after warm-up frames. "CPU ms" is the process's CPU
time per frame (llvmpipe's threads included), the cost on an otherwise idle core; with other
jobs on the cores, wall time exceeds it. The 1-minute load average is printed with every round:
compare figures only between runs under similar load.
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing as mp
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
CONFIG = REPO / "configs" / "rock_pile.yaml"
WIDTH, HEIGHT = 320, 240
WARMUP_FRAMES = 3
TARGET_GL_MS = 25.0


def gl_worker(conn, cache_dir: str, threads: int, views, projection, positions, orientations) -> None:
    """Child process: set up one GLRenderer with `threads` llvmpipe threads, then time `n`
    frames per request until asked to stop (None), cycling through `views`."""
    from harness.core.seeds import world_seed
    from harness.config.load import load_experiment
    from harness.experiment.glrender import GLRenderer
    from harness.worlds import world_recipe
    from harness.worlds.build import GROUND_VISUAL_MARGIN_M

    cfg = load_experiment(CONFIG)
    recipe, _ = world_recipe(cfg.world, world_seed(cfg.seed, cfg.world.seed), Path(cache_dir))
    renderer = GLRenderer(WIDTH, HEIGHT, threads=threads)
    start = time.perf_counter()
    renderer.set_world(recipe, cfg.world.extent_m + GROUND_VISUAL_MARGIN_M)
    renderer.set_snake(cfg.snake)
    upload_s = time.perf_counter() - start
    frame = np.zeros((HEIGHT, WIDTH, 3), dtype=np.uint8)
    walk = itertools.cycle(views)
    conn.send(upload_s)
    while True:
        n = conn.recv()
        if n is None:
            break
        for _ in range(WARMUP_FRAMES):
            renderer.render(next(walk), projection, positions, orientations, out=frame)
        times, cpu = [], time.process_time()
        for _ in range(n):
            view = next(walk)
            begin = time.perf_counter()
            renderer.render(view, projection, positions, orientations, out=frame)
            times.append(time.perf_counter() - begin)
        conn.send((times, (time.process_time() - cpu) / n))
    renderer.close()
    conn.close()


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "load average: %.2f, %.2f, %.2f" % os.getloadavg()


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=30, help="timed frames per round and renderer")
    parser.add_argument("--rounds", type=int, default=3, help="rounds over all renderers")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="llvmpipe thread counts to time (0 = none)")
    parser.add_argument("--cache-dir", type=Path, default=None, help="world cache (default: $HARNESS_CACHE_DIR)")
    parser.add_argument("--step-m", type=float, default=0.01, help="camera target's move per OpenGL frame [m] (0 = still)")
    args = parser.parse_args(argv)

    from harness.core.seeds import world_seed
    from harness.config.load import load_experiment
    from harness.experiment.render import FollowCamera, FrameRenderer
    from harness.robot.snake import Snake
    from harness.robot.urdf import write_snake_urdf
    from harness.sim.engine import BulletEngine
    from harness.sim.scene import Pose, lay_snake
    from harness.core.bullet import new_client
    from harness.worlds import build_world, default_cache_dir, world_recipe

    cache_dir = args.cache_dir or default_cache_dir()
    cfg = load_experiment(CONFIG)
    seed = world_seed(cfg.seed, cfg.world.seed)
    print(f"world {cfg.world.type}, {cfg.world.rocks} rocks, seed {seed}, cache {cache_dir}", flush=True)
    start = time.perf_counter()
    recipe, info = world_recipe(cfg.world, seed, cache_dir)
    print(f"recipe: cache {info['cache']}, {time.perf_counter() - start:.1f} s, {recipe.n_rocks} rocks", flush=True)

    client = new_client(cfg.trial.physics_rate_hz)
    world = build_world(client, cfg.world, seed, cache_dir)
    snake = Snake.spawn(client, cfg.snake, write_snake_urdf(cfg.snake, cache_dir / "urdf"), (0.0, 0.0, 1.0), 0.0)
    q0 = np.zeros(snake.n_joints)
    lay_snake(cfg, BulletEngine(client, snake, world.ground_id), Pose(0.0, 0.0, 0.0), q0, np.random.default_rng(cfg.seed))
    for _ in range(int(cfg.trial.physics_rate_hz)):
        client.stepSimulation()
    camera = FollowCamera(client, cfg.video.camera, WIDTH, HEIGHT)
    target = camera.follow(0.0, snake.centroid())
    view = camera.view(target)
    # back and forth over 2 m along x at step_m per frame (one view when still)
    views = [list(camera.view(target + [args.step_m * abs(k - 200), 0.0, 0.0])) for k in range(400 if args.step_m else 1)]
    positions, orientations = snake.link_poses()
    tiny = FrameRenderer(client, "tiny", WIDTH, HEIGHT)

    ctx = mp.get_context("spawn")
    workers = {}
    for threads in args.threads:
        parent, child = ctx.Pipe()
        process = ctx.Process(
            target=gl_worker,
            args=(child, str(cache_dir), threads, views, list(camera.projection), positions, orientations),
        )
        process.start()
        workers[threads] = (parent, process)
    uploads = {threads: conn.recv() for threads, (conn, _) in workers.items()}

    names = ["tiny"] + [f"gl x{t}" for t in args.threads]
    times: dict[str, list[float]] = {name: [] for name in names}
    loads: dict[str, list[float]] = {name: [] for name in names}
    cpus: dict[str, list[float]] = {name: [] for name in names}
    for r in range(args.rounds):
        order = names[r % len(names):] + names[: r % len(names)]
        for name in order:
            loads[name].append(os.getloadavg()[0])
            if name == "tiny":
                for _ in range(WARMUP_FRAMES):
                    tiny.render(view, camera.projection)
                cpu = time.process_time()
                for _ in range(args.frames):
                    begin = time.perf_counter()
                    tiny.render(view, camera.projection)
                    times[name].append(time.perf_counter() - begin)
                cpus[name].append((time.process_time() - cpu) / args.frames)
            else:
                conn = workers[int(name.split("x")[1])][0]
                conn.send(args.frames)
                round_times, round_cpu = conn.recv()
                times[name].extend(round_times)
                cpus[name].append(round_cpu)
        print(f"round {r + 1}/{args.rounds}: {uptime()}", flush=True)
    for conn, process in workers.values():
        conn.send(None)
        process.join()
    client.disconnect()

    print()
    print(f"320x240 frame, default pile ({recipe.n_rocks} rocks, {sum(len(f) for f in recipe.rock_faces)} triangles), "
          f"{args.rounds} rounds x {args.frames} frames")
    print(f"{'renderer':<10} {'median ms':>10} {'p10 ms':>8} {'p90 ms':>8} {'CPU ms':>7} {'load 1-min':>11} {'upload s':>9}")
    for name in names:
        ms = np.asarray(times[name]) * 1e3
        upload = "-" if name == "tiny" else f"{uploads[int(name.split('x')[1])]:.2f}"
        print(
            f"{name:<10} {statistics.median(ms):>10.1f} {np.percentile(ms, 10):>8.1f} {np.percentile(ms, 90):>8.1f} "
            f"{1e3 * statistics.median(cpus[name]):>7.1f} "
            f"{statistics.median(loads[name]):>11.2f} {upload:>9}"
        )
    best = min(statistics.median(np.asarray(times[n]) * 1e3) for n in names[1:]) if len(names) > 1 else float("nan")
    print(f"target: OpenGL <= {TARGET_GL_MS:.0f} ms per frame; best OpenGL median {best:.1f} ms; {uptime()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
