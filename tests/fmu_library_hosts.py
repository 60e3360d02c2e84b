"""Hosts of the Python FMUs' FMI library, shared by tests/test_fmu_library.py (the checks) and
benchmarks/fmu_library.py (the figures): a user's process, valgrind's loader suppression and its error reports."""

from __future__ import annotations

import re
import textwrap

USER_SCRIPT = textwrap.dedent(
    """
    import sys
    from fmpy import simulate_fmu
    for path in sys.argv[1:]:
        result = simulate_fmu(path, stop_time=0.05, output_interval=0.01)  # load, run and free, as a user does
        assert len(result) == 6, path
    print("done")
    """
)
"""A user's process: load, run and free each FMU given on its command line through fmpy; prints "done"."""

# ld.so's strncmp reads 8 bytes at a time past a string's end while it expands $ORIGIN in rpaths: a known
# false report of this valgrind on glibc 2.36, in every process that loads a library with an rpath.
LOADER_SUPPRESSION = """{
   ld.so rpath expansion reads whole words (valgrind false positive)
   Memcheck:Addr8
   fun:strncmp
   fun:is_dst
   ...
}
"""


def error_reports(valgrind_output: str) -> list[str]:
    """valgrind's error reports (each a block of lines), without the heap and leak summaries."""
    blocks = re.split(r"\n==\d+== \n", valgrind_output)
    return [b for b in blocks if re.search(r"(Invalid|uninitialised|free'd|Mismatched|overlap)", b)]
