"""Render and cache Mitsuba 3's every-order references of the scenes of ``scenes.py`` (issue 30).

Usage (from the checkout's root; hours of CPU, run it nice'd in the background)::

    nice -n 10 python benchmarks/multiple/make_references.py [--set training|evaluation|all] [--names NAME ...]
        [--budget-cpu S] [--extend] [--log FILE]

The stored references were made by ``--set evaluation --budget-cpu 3600``
then ``--set training --budget-cpu 1200``, both with ``--log
references/make_references.log`` (the log is kept beside them).
``--extend`` renders more chunks for the stored references that are
flagged, within ``--budget-cpu``.

For each scene with no ``references/<name>.npz`` yet (a stored one is
only read: a rerun renders nothing):

1. **Pilot**: one chunk of ``chunk_spp`` paths a pixel for each of the two
   seeds (:data:`scenes.SEEDS`), with ``cavis.render.mitsuba.MitsubaRenderer``
   (every order: ``render.max_order = None``; Russian roulette off, as that
   module always has it: ``rr_depth = 2**30``). The noise of their mean,
   ``rel_rmse(a, b) / 2``, falls as ``1 / sqrt(spp)``; the spp a seed needs
   for :data:`TARGET` (0.027, under the goal 0.03) follows.
2. **Plan**: every scene's need in CPU seconds; the CPU budget
   (``--budget-cpu``, default 3600 s: one core for an hour) is shared out by
   water-filling: scenes needing less than an equal share get their need, the
   rest split what is left. A scene whose share buys less than its need is
   rendered to its share and stored with the noise it reached, ``flagged``.
3. **Render**: each seed's image is the mean of its chunks; chunk ``k`` of
   seed ``s`` uses Mitsuba sampler seed ``MitsubaRenderer(..., seed=1000 s + k)``
   (so the two seeds' chunks never share a sampler seed). After the planned
   chunks, while the noise is over the goal and the share allows, one more
   chunk a seed. The reference is stored every four chunks a seed (flagged
   until its noise is under the goal), so a killed run loses at most four
   and ``--extend`` goes on from the last one stored.

Each ``.npz`` holds ``images`` (2, H, W, 3) float32 (seed 1, seed 2), and
``spp`` (per seed), ``chunk_spp``, ``seeds``, ``noise`` (of their mean),
``flagged``, ``seconds`` (wall), ``cpu_seconds`` (the process's CPU time,
every thread), ``mitsuba``, ``variant``, ``commit`` (cavis's), ``roulette``,
``scene_toml`` (``render.spp`` = the spp per seed), ``state`` (JSON) and
``key`` (scene and state: ``scenes.Case.key``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import scenes  # noqa: E402

#: the noise a plan aims at (under the goal scenes.NOISE_GOAL, for the estimate's own scatter)
TARGET = 0.027
#: the default CPU budget of the whole set, in CPU seconds
BUDGET_CPU = 3600.0
#: spp of a chunk (the pilot is one chunk a seed): the dense scene's paths are long and its
#: frames must stay under cavis.render.mitsuba.MAX_FRAME_SECONDS as that module estimates them
CHUNK_SPP = {"dense": 4}
DEFAULT_CHUNK = 16


def commit():
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=scenes.HERE, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


class Job:
    """The chunks of one scene rendered so far, both seeds."""

    def __init__(self, case, stored=None):
        self.case = case
        self.chunk = CHUNK_SPP.get(case.name, DEFAULT_CHUNK)
        self.scene = case.scene.replace(**{"render.spp": self.chunk})
        self.balls = case.metaballs()
        self.sums = {s: None for s in scenes.SEEDS}
        self.chunks = 0
        self.seconds = 0.0
        self.cpu = 0.0
        self.variant = None
        self.spent_before = 0.0  # CPU seconds of a stored reference extended (not counted in this run's budget)
        if stored is not None:  # go on from a stored reference: its chunks, its seeds' sums, its time
            self.chunk = stored["chunk_spp"]
            self.scene = case.scene.replace(**{"render.spp": self.chunk})
            self.chunks = stored["spp"] // self.chunk
            for s, image in zip(scenes.SEEDS, stored["images"]):
                self.sums[s] = image.astype(np.float64) * self.chunks
            self.seconds, self.cpu, self.spent_before = stored["seconds"], stored["cpu_seconds"], stored["cpu_seconds"]
            self.variant = stored["variant"]

    def render_round(self):
        """One more chunk for each seed."""
        from cavis.render.mitsuba import MitsubaRenderer

        t0, c0 = time.perf_counter(), time.process_time()
        for s in scenes.SEEDS:
            renderer = MitsubaRenderer(self.scene, seed=1000 * s + self.chunks)
            self.variant = renderer.variant
            image = renderer.render(self.balls).astype(np.float64)
            self.sums[s] = image if self.sums[s] is None else self.sums[s] + image
        self.chunks += 1
        self.seconds += time.perf_counter() - t0
        self.cpu += time.process_time() - c0

    def images(self):
        return np.stack([self.sums[s] / self.chunks for s in scenes.SEEDS]).astype(np.float32)

    def noise(self):
        a, b = self.images()
        return scenes.noise_of_mean(a, b)

    @property
    def cpu_per_round(self):
        return self.cpu / max(self.chunks, 1)

    @property
    def cpu_now(self):
        """CPU seconds of this run (a stored reference's earlier time left out)."""
        return self.cpu - self.spent_before

    def rounds_needed(self):
        """Rounds (chunks a seed) for TARGET, from the noise so far (1 / sqrt(spp))."""
        return max(self.chunks, math.ceil(self.chunks * (self.noise() / TARGET) ** 2))

    def save(self, folder):
        import mitsuba

        from cavis.atomic import atomic_path
        from cavis.scene import scene_to_toml

        images = self.images()
        noise = scenes.noise_of_mean(images[0], images[1])
        spp = self.chunk * self.chunks
        path = scenes.reference_path(self.case.name, folder)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(
                fh, images=images, spp=np.int64(spp), chunk_spp=np.int64(self.chunk),
                seeds=np.array(scenes.SEEDS, np.int64), noise=np.float64(noise),
                flagged=np.bool_(noise > scenes.NOISE_GOAL), seconds=np.float64(self.seconds),
                cpu_seconds=np.float64(self.cpu), mitsuba=np.str_(metadata.version("mitsuba")),
                variant=np.str_(self.variant), commit=np.str_(commit()),
                roulette=np.str_("off: volpath rr_depth = 2**30 (cavis.render.mitsuba.NO_ROULETTE)"),
                scene_toml=np.str_(scene_to_toml(self.case.scene.replace(**{"render.spp": spp}))),
                state=np.str_(json.dumps(dataclasses.asdict(self.case.state), default=str)),
                key=np.str_(self.case.key()))
        return path, noise, spp


def water_fill(needs, budget):
    """Shares of ``budget`` for ``needs`` (dict name -> CPU seconds): the small ones in full, the rest equal."""
    shares, left, todo = {}, budget, sorted(needs, key=needs.get)
    while todo:
        equal = left / len(todo)
        name = todo[0]
        if needs[name] <= equal:
            shares[name] = needs[name]
            left -= needs[name]
            todo.pop(0)
        else:
            for name in todo:
                shares[name] = equal
            break
    return shares


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--budget-cpu", type=float, default=BUDGET_CPU, help="CPU seconds for the scenes to render")
    parser.add_argument("--names", nargs="*", default=None, help="scenes (default: those of --set)")
    parser.add_argument("--set", choices=("training", "evaluation", "all"), default="all",
                        help="the scenes to render when --names is not given (default: all)")
    parser.add_argument("--extend", action="store_true",
                        help="render more chunks for stored references that are flagged (noise over the goal) "
                             "instead of skipping them; their chunks' seeds go on where they stopped")
    parser.add_argument("--folder", default=str(scenes.REFERENCES))
    parser.add_argument("--log", default=None, help="also append the progress lines to this file")
    args = parser.parse_args(argv)

    def log(text):
        line = f"{time.strftime('%H:%M:%S')} {text}"
        print(line, flush=True)
        if args.log:
            with open(args.log, "a", encoding="utf-8") as fh:
                fh.write(line + "\n")

    if args.names is not None:
        names = args.names
    else:
        names = [c.name for c in scenes.CASES.values() if args.set in ("all", c.set)]
    todo, stored = [], {}
    for name in names:
        case = scenes.CASES[name]
        ref = scenes.read_reference(name, args.folder)
        if ref is not None:
            fresh = scenes.stored_key_matches(case, ref)
            note = "" if fresh else " (STALE: rendered for another scene or state)"
            if args.extend and fresh and ref["flagged"]:
                log(f"{name}: stored, {ref['spp']} spp a seed, noise {ref['noise']:.4f}: extending")
                stored[name] = ref
                todo.append(case)
                continue
            log(f"{name}: stored, {ref['spp']} spp a seed, noise {ref['noise']:.4f}{note}; not rendered")
            continue
        todo.append(case)
    if not todo:
        return 0
    log(f"pilots: {', '.join(c.name for c in todo)}; budget {args.budget_cpu:.0f} CPU s")
    jobs = {}
    for case in todo:
        job = jobs[case.name] = Job(case, stored.get(case.name))
        job.render_round()
        log(f"{case.name}: pilot 2 x {job.chunk} spp, {job.seconds:.1f} s wall, {job.cpu:.1f} CPU s, "
            f"noise {job.noise():.4f} -> {job.rounds_needed() * job.chunk} spp a seed for {TARGET}")
    spent = sum(j.cpu_now for j in jobs.values())
    needs = {n: (j.rounds_needed() - j.chunks + 1) * j.cpu_per_round for n, j in jobs.items()}
    shares = water_fill(needs, max(args.budget_cpu, spent))
    for name, job in jobs.items():
        rounds = max(job.chunks, min(job.rounds_needed(), job.chunks - 1 + int(shares[name] // job.cpu_per_round)))
        log(f"{name}: plan {rounds * job.chunk} spp a seed ({rounds} chunks), need {needs[name]:.0f} CPU s, "
            f"share {shares[name]:.0f} CPU s")
        while job.chunks < rounds:
            job.render_round()
            if job.chunks % 4 == 0 or job.chunks == rounds:
                job.save(args.folder)  # a kill loses at most four rounds: --extend goes on from here
                log(f"  {name}: {job.chunks * job.chunk} spp a seed, noise {job.noise():.4f}, {job.cpu:.0f} CPU s")
        # the estimate scatters: top up while over the goal and within the share
        while job.noise() > scenes.NOISE_GOAL and job.cpu_now + job.cpu_per_round <= shares[name]:
            job.render_round()
            log(f"  {name}: top-up to {job.chunks * job.chunk} spp a seed, noise {job.noise():.4f}")
        path, noise, spp = job.save(args.folder)
        flag = "" if noise <= scenes.NOISE_GOAL else f"  FLAGGED: over {scenes.NOISE_GOAL}"
        log(f"{name}: stored {path.name}: 2 x {spp} spp, noise {noise:.4f}, {job.seconds:.0f} s wall, "
            f"{job.cpu:.0f} CPU s{flag}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
