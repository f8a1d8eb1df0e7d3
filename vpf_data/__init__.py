"""vpf_data: scenes, paths, the flight model, rendering, metrics and LeRobot datasets.

    vpf-data paths            # the registered reference paths as JSON

Everything here runs without a neural network; `vpf_policy` builds on it, never the reverse.
"""

__version__ = "0.1.0"
