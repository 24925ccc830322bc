"""Monte-Carlo sweeps: many seeded episodes of a tree over a grid of parameters.

- :mod:`.grid`: ``--grid`` options as cells, and each episode's seed;
- :mod:`.execution`: running (and resuming) the episodes, locally or on Ray;
- :mod:`.statistics`: Wilson intervals and the per-cell figures;
- :mod:`.report`: ``report.md`` and its plot.
"""

from .execution import EPISODE_KEYS, RaySession, check_cells, default_workers, read_episodes, run_episode, run_sweep
from .grid import Cell, episode_seed, parse_grid
from .report import write_report
from .statistics import cell_stats, wilson

__all__ = ["EPISODE_KEYS", "Cell", "RaySession", "cell_stats", "check_cells", "default_workers", "episode_seed",
           "parse_grid", "read_episodes", "run_episode", "run_sweep", "wilson", "write_report"]
