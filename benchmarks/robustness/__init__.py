"""The robust hybrid under perception error: success curves over a sweep of seeded points.

Each point (:mod:`.points`) is one run of the strategy benchmark
(:mod:`benchmarks.compare_strategies`: the same seeded episodes, worker processes, journal, Wilson
intervals, contact categories) with one perception error or episode variation, the feeder and the
site moved within ±16 cm: position-only perception noise 0–10 mm (every strategy, the hybrid as
published beside the robust one: the published findings as curves; and the learned policy over
the options, given its ``--checkpoint``), a 1 cm calibration bias along
each world axis, a new Voronoi patch per episode, and the assembly site turned by 10–30° under exact
perception (the hybrid). Success is measured from the simulated block pose (within 5 mm and 5° of
its slot, released, at rest).

Outputs: ``OUT.json`` (one row per point, strategy and robot; per point its output, the episodes
run now, wall time and summed episode compute), ``OUT.md`` (the table and what the sweep cost),
``OUT.png`` (a panel per group, success rate with 95 % Wilson intervals, the 95 % line dotted),
and per point the strategy benchmark's own ``OUT.<point>.json`` and journal. Ctrl-C or SIGTERM
stops it with every finished episode journaled (exit 130 / 143); the same command resumes, and
a larger ``--episodes`` runs only the new seeds.

Usage: ``python -m benchmarks.robustness --json OUT.json [--points noise,bias,patches,yaw or
point names] [--robots iiwa14,iiwa7] [--strategies hybrid,hybrid_published,planning_only,dmp_only]
[--checkpoint POLICY.zip] [--episodes 10] [--seeds START] [--workers N] [--backend pool|ray]
[--address HOST:PORT] [--no-progress]``. The goal points of the robustness issue take more
episodes: e.g. ``--points noise_5,noise_10,bias --episodes 50`` and ``--points patches
--episodes 100``.
"""

from benchmarks.robustness.cli import main

__all__ = ["main"]
