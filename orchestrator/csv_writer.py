"""A CSV writer process: reads rows of float64 from stdin, appends them to a CSV file as text.

Formatting floats with ``repr`` costs about as much as a whole co-simulation step, so a single run hands
its rows, as raw bytes, to this process, which formats them on another core. It imports nothing but the
standard library (it starts with ``python -I -S``) and flushes every block it receives, so whatever
reached it is on disk even if the simulating process dies; at end of input it exits.

Usage: ``python -I -S csv_writer.py OUT.csv CODES``: one letter per column, the time column included:
``r`` a Real (``repr``), ``i`` an Integer (a 32-bit integer, exact in a float64), ``b`` a Boolean (0/1).
"""

import sys
from array import array


def _formatter(code):
    if code == "r":
        return repr
    return lambda v: str(int(v))


def main() -> int:
    path, codes = sys.argv[1], sys.argv[2]
    columns = len(codes)
    record = 8 * columns
    plain = set(codes) == {"r"}
    formats = [_formatter(c) for c in codes]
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
            starts = range(0, len(rows), columns)
            if plain:
                lines = (",".join(map(repr, rows[i : i + columns])) for i in starts)
            else:
                lines = (",".join(f(v) for f, v in zip(formats, rows[i : i + columns], strict=True)) for i in starts)
            out.write("".join(line + "\n" for line in lines))
            out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
