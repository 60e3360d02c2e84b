"""A CSV writer process: reads rows of float64 from stdin, appends them to a CSV file as text.

Formatting floats with ``repr`` costs about as much as a whole co-simulation step, so a single run hands
its rows, as raw bytes, to this process, which formats them on another core. It imports nothing but the
standard library (it starts with ``python -I -S``) and flushes every block it receives, so whatever
reached it is on disk even if the simulating process dies; at end of input it exits.

Usage: ``python -I -S csv_writer.py OUT.csv COLUMNS`` (COLUMNS counts the time column too).
"""

import sys
from array import array


def main() -> int:
    path, columns = sys.argv[1], int(sys.argv[2])
    record = 8 * columns
    stdin = sys.stdin.buffer
    pending = b""
    with open(path, "a", newline="") as out:
        while True:
            chunk = stdin.read1(1 << 20)
            if not chunk:
                break
            data = pending + chunk
            whole = len(data) - len(data) % record
            pending = data[whole:]
            values = array("d")
            values.frombytes(data[:whole])
            rows = values.tolist()
            out.write("".join(",".join(map(repr, rows[i : i + columns])) + "\n" for i in range(0, len(rows), columns)))
            out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
