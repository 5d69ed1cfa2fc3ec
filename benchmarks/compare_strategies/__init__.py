"""Planning-only vs DMP-only vs hybrid (vs a learned option policy) on the same seeded episodes.

Every cell of the grid strategy × robot × perception (``exact``, ``position_only``) × goal-offset
condition runs N seeded episodes (seeds START..START+N-1, the same for every strategy). The
conditions move the feeder and the assembly site:

- ``none``: not at all;
- ``x16``: both +16 cm along x;
- ``x40``: both +40 cm along x;
- ``uniform16``: each uniformly within ±16 cm in x and y;
- ``uniform8``: each uniformly within ±8 cm (not in the default grid: for patches of several
  blocks, whose outer slots a ±16 cm offset can put beyond the arms' reach).

``--checkpoint PATH.zip`` adds the fourth strategy, ``learned_options``: a policy trained over
the options env by ``scripts.train`` (its sidecar ``PATH.json`` beside it), run with
deterministic actions on the same seeded episodes; its setup effort is the hybrid's (the options
it runs) plus its training (env steps, simulated and wall-clock time). ``--bias X,Y,Z`` (m,
world) adds a systematic error, as a camera calibration error, to every position that
position-only perception reports, for every strategy (exact perception has none); a policy
trained under a bias has learnt to correct that bias. ``--noise MM`` adds position-only
perception's Gaussian error (standard deviation, one draw per object and episode),
``--site-yaw DEG`` turns the assembly site in every episode (known to the strategies told the
orientation) and ``--patch-seeds`` gives episode k Voronoi patch k instead of patch 0
(:mod:`benchmarks.compare_strategies.variations`); ``benchmarks.robustness`` sweeps them.

``--blocks K`` builds K-block patches (one tree run per block; ``dmp_only`` places one block
only and is left out, and so is ``learned_options``, trained on one), success meaning every block
in its slot; errors are the worst block's.

Per cell it reports the success rate with a 95 % Wilson score interval; the final block position
error (mm, median and mean) and orientation error (deg); the execution time (simulated s); the
TCP path length (m) and the mean squared jerk of the TCP path (third finite difference of the
10 ms samples, m²/s⁶); the peak robot contact force (N); collisions, the number of episodes whose
peak contact force exceeds 150 N; the setup effort (stored configurations used; number, total
duration and path length of the demonstrations used); and the compute time per decision (ms,
the episode's wall-clock time divided by its number of behaviour-tree leaf results).

Episodes run in worker processes (:mod:`hybrid_env.execution`), one fresh process per episode,
on this machine (``--backend pool``, the default) or on a Ray cluster (``--backend ray
[--address HOST:PORT]``, else ``RAY_ADDRESS``, else a local Ray instance; a cluster that cannot
be reached is refused before any episode starts; an episode whose worker or node dies is run
again):
OMPL's random number generator is process-wide and can be seeded only once, so each episode
seeds it with its own seed, and the results do not depend on the number of workers or on the
order of the episodes. Every finished episode is appended to a JSONL journal next to the JSON
output (``OUT.json`` → ``OUT.episodes.jsonl``), flushed and synced as it ends; a new run skips
the episodes already journaled, and the tables are computed from the journal. An episode that
raises (or whose worker process dies) is journaled as a failure with its error (``error``; its
metrics NaN) and the run goes on. A garbage line in the journal is an error naming the file and
the line; an unfinished last line (a run killed while writing it) is dropped with a warning.
Each record carries the node it ran on (``node``), its wait from submission to start
(``wait_s``) and the backend's own time for it (``overhead_s``: hand-over to a worker, the
worker's start and the result's return); the JSON's ``scheduling`` and the last printed line
give that overhead per episode against the episode's compute time.

Ctrl-C (SIGINT) or SIGTERM stops the run: no new episode starts; the running ones have 10 s to
finish (and are journaled), then they are killed (a second Ctrl-C kills them at once); the
tables of the finished episodes are written (``missing`` counts the others; no figures), and
the run exits with 130 (SIGTERM: 143) after one line saying what was kept and the command that
resumes it (the same command). The worker processes ignore both signals and die with the main
process whatever ends it, SIGKILL included.

Outputs: ``OUT.json``, ``OUT.csv``, ``OUT.md``, the 3-D TCP path of the first episode of each
strategy in the position-only / uniform16 cell (``OUT.trajectory_<robot>_<strategy>.png``) and a
bar chart per condition of success rate and orientation error (``OUT.bars_<condition>.png``).

``--quick`` runs the iiwa 14, both perceptions, conditions none and uniform16, 2 episodes, and
skips ``dmp_only`` (its long DMP runs into the tick limit: about 85 s of compute per episode)
and ``hybrid_published`` (the hybrid before contact sensing and recovery).

Usage: ``python -m benchmarks.compare_strategies [--quick] --json OUT.json [--episodes N]
[--seeds START] [--workers N] [--backend pool|ray] [--address HOST:PORT] [--robots iiwa14,iiwa7]
[--strategies hybrid,...] [--perceptions exact,position_only]
[--conditions none,x16,x40,uniform16,uniform8] [--blocks K] [--checkpoint PATH.zip]
[--bias X,Y,Z] [--noise MM] [--site-yaw DEG] [--patch-seeds] [--no-progress]``
"""

from benchmarks.compare_strategies.cli import main

__all__ = ["main"]
