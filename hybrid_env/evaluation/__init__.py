"""Episode records and the metrics shared by the benchmarks and the scripts.

- :mod:`~hybrid_env.evaluation.records`: :class:`EpisodeRecord`, one episode of the strategy
  comparison as the journal stores it (JSON), and the key that identifies an episode;
- :mod:`~hybrid_env.evaluation.metrics`: the figures of one episode (errors, times, TCP path
  length, mean squared jerk, contact forces) from its :class:`hybrid_env.strategies.EpisodeResult`;
- :mod:`~hybrid_env.evaluation.cells`: the figures of a cell of episodes: success rate with its
  Wilson score interval, medians and means of the finite values, collisions, the episodes that
  broke a safety limit.
"""

from hybrid_env.evaluation.cells import (
    COLLISION_CATEGORIES,
    COLLISION_FORCE,
    CONFIDENCE_LEVEL,
    aggregate,
    finite_median,
    limit_violations,
    median_mean,
    wilson_interval,
)
from hybrid_env.evaluation.metrics import (
    SAMPLE_PERIOD,
    episode_metrics,
    mean_squared_jerk,
    path_length,
)
from hybrid_env.evaluation.records import (
    DETERMINISTIC_FIELDS,
    KEY_FIELDS,
    NO_BIAS,
    EpisodeRecord,
    EpisodeRecordError,
    Key,
    episode_key,
)

__all__ = [
    "COLLISION_CATEGORIES",
    "COLLISION_FORCE",
    "CONFIDENCE_LEVEL",
    "DETERMINISTIC_FIELDS",
    "KEY_FIELDS",
    "NO_BIAS",
    "SAMPLE_PERIOD",
    "EpisodeRecord",
    "EpisodeRecordError",
    "Key",
    "aggregate",
    "episode_key",
    "episode_metrics",
    "finite_median",
    "limit_violations",
    "mean_squared_jerk",
    "median_mean",
    "path_length",
    "wilson_interval",
]
