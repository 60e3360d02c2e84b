"""The engine's limits and its own exit status, in a module that imports nothing (the command line reads
them for its help texts without loading the engine)."""

DEFAULT_MAX_STEPS = 10_000_000
"""Communication steps a run may have unless told otherwise (``max_steps``, ``--max-steps``): 1000 s of
simulated time at 0.1 ms, hours of wall time; far more is a typo (``--step 1e-300``) that would fill the disk."""
MAX_SAMPLES = 1_000_000
"""Samples a study may have unless told otherwise (``max_samples``, ``--max-samples``): a million runs are days
on a cluster; 10^9 is a typo in ``samples`` or a grid."""
EXIT_STUCK = 3
"""The exit status of a process the watchdog ended (an FMU stuck in native code past --step-timeout)."""
