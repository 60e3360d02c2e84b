"""The FMI status values (FMI 2.0 fmi2Status, FMI 3.0 fmi3Status: the same numbers), one definition for every
module that reads a status."""

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
NOT_OK = -2
"""``status & NOT_OK`` is nonzero for every status but OK (0) and Warning (1), negative ones included:
the one test the hot path makes."""
