"""A CSV writer process: reads blocks of rows from stdin, appends them to a CSV file as text.

Formatting floats with ``repr`` (the shortest text that reads back bit for bit) costs about half a
microsecond per value, about as much as a whole co-simulation step with C FMUs, so a single run hands its
rows to this process, which formats them on another core. It imports nothing but the standard library (it
starts with ``python -I -S``) and writes every block it receives, so whatever reached it is on disk even if
the simulating process dies; at end of input it exits.

Its input is a sequence of messages, each a kind byte, the payload's length (8 bytes, little-endian) and
the payload: ``r`` rows as raw float64 values, which it formats; ``t`` rows the simulating process
formatted itself (UTF-8 text, whole lines), which it appends as they are. The simulating process formats
a block itself when this process is still busy with the previous ones (its pipe is not empty): when the
steps are faster than the formatting, the two share it, on two cores. Both format with :func:`format_rows`,
so the file is the same whoever formatted which block. A message cut short by the end of input (a
simulating process that died) is dropped whole.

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

HEADER = 9  # the kind byte and the payload's length
RAW, TEXT = b"r", b"t"


def _formatter(code):
    if code == "r":
        return repr
    return lambda v: str(int(v))


def formatters(codes):
    """The formatting of each column (None: every one is a Real, formatted with repr)."""
    return None if set(codes) == {"r"} else [_formatter(c) for c in codes]


def format_rows(values, columns, formats=None):
    """Rows of ``columns`` values each (a flat list of floats) as CSV lines; ``formats`` from :func:`formatters`."""
    starts = range(0, len(values), columns)
    if formats is None:
        lines = (",".join(map(repr, values[i : i + columns])) for i in starts)
    else:
        lines = (",".join(f(v) for f, v in zip(formats, values[i : i + columns], strict=True)) for i in starts)
    return "".join(line + "\n" for line in lines)


def header(kind, size):
    """The head of one message of the input (module docstring): its kind, its payload's length."""
    return kind + size.to_bytes(8, "little")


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
    formats = formatters(codes)
    stdin = sys.stdin.buffer
    pending = bytearray()
    while True:
        chunk = stdin.read1(1 << 20)
        if not chunk:
            break
        pending += chunk
        out = []
        at = 0
        while len(pending) - at >= HEADER:
            size = int.from_bytes(pending[at + 1 : at + HEADER], "little")
            end = at + HEADER + size
            if end > len(pending):
                break  # the rest of this message is still on its way
            payload = pending[at + HEADER : end]
            if pending[at : at + 1] == TEXT:
                out.append(bytes(payload))
            else:
                values = array("d")
                values.frombytes(payload)
                out.append(format_rows(values.tolist(), columns, formats).encode())
            at = end
        del pending[:at]
        if out:
            _append(fd, b"".join(out))
    os.close(fd)
    return 0


if __name__ == "__main__":
    sys.exit(main())
