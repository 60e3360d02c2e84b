"""A CSV writer process: reads rows of float64 from stdin, appends them to a CSV file as text.

Formatting floats with ``repr`` costs about as much as a whole co-simulation step, so a single run hands
its rows, as raw bytes, to this process, which formats them on another core. It imports nothing but the
standard library (it starts with ``python -I -S``) and writes every block it receives, so whatever
reached it is on disk even if the simulating process dies; at end of input it exits.

It runs in a session of its own and ignores SIGINT and SIGTERM: a Ctrl-C or a termination signal is for
the simulating process, which then ends its input; the rows already sent are written all the same. If a
write fails (a full disk), the file is cut back to its last whole row, ``errno:<n>`` goes to stderr, and
the process exits with status 3.

Usage: ``python -I -S csv_writer.py FD CODES``: FD is the open file descriptor of the CSV file (opened by
the parent without following links); one letter per column, the time column included: ``r`` a Real
(``repr``), ``i`` an Integer (a 32-bit integer, exact in a float64), ``b`` a Boolean (0/1).
"""

import os
import signal
import sys
from array import array


def _formatter(code):
    if code == "r":
        return repr
    return lambda v: str(int(v))


def append_rows(fd, data):
    """Write ``data`` (whole rows) at the end of ``fd``. If a write fails (a full disk), cut the file back to
    its last whole row, so that it holds every row written completely and no partial one, and return the
    OSError; None when all was written. (Also used by the in-process recorder, orchestrator.observers.)"""
    start = os.lseek(fd, 0, os.SEEK_END)
    done = 0
    view = memoryview(data)
    try:
        while done < len(data):
            done += os.write(fd, view[done:])
    except OSError as exc:
        try:
            os.ftruncate(fd, start + data.rfind(b"\n", 0, done) + 1)
        except OSError:
            pass
        return exc
    return None


def _append(fd, data):
    error = append_rows(fd, data)
    if error is not None:
        sys.stderr.write(f"errno:{error.errno}\n")
        sys.stderr.flush()
        sys.exit(3)


def main() -> int:
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, signal.SIG_IGN)
    fd, codes = int(sys.argv[1]), sys.argv[2]
    columns = len(codes)
    record = 8 * columns
    plain = set(codes) == {"r"}
    formats = [_formatter(c) for c in codes]
    stdin = sys.stdin.buffer
    pending = b""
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
        _append(fd, "".join(line + "\n" for line in lines).encode())
    os.close(fd)
    return 0


if __name__ == "__main__":
    sys.exit(main())
