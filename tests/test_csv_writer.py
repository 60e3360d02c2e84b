"""The CSV writer process (orchestrator.csv_writer) and the recorder that shares the formatting with it:
blocks of raw values and blocks formatted by the simulating process land in order, as the same text, and a
message cut short by a dying sender is dropped whole."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from array import array
from pathlib import Path

from systems_for_tests import loop_system

from orchestrator import csv_writer, observers
from orchestrator.csv_writer import RAW, TEXT, format_rows, formatters, header
from orchestrator.execution import Execution
from orchestrator.observers import output_observers

WRITER = Path(csv_writer.__file__)


def test_raw_and_text_blocks_are_written_in_order_as_the_same_text_and_a_cut_one_is_dropped(tmp_path):
    codes = "rib"  # a Real, an Integer, a Boolean
    rows = [[k * 0.1, float(k - 3), float(k % 2)] for k in range(9)] + [[1e-300, -(2.0**31), 1.0], [-0.0, 7.0, 0.0]]
    flat = [v for row in rows for v in row]
    path = tmp_path / "out.csv"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o644)
    proc = subprocess.Popen([sys.executable, "-I", "-S", str(WRITER), str(fd), codes], stdin=subprocess.PIPE,
                            pass_fds=(fd,))  # fmt: skip
    os.close(fd)
    blocks = [flat[0:9], flat[9:21], flat[21:33]]
    for k, block in enumerate(blocks):
        if k == 1:  # formatted by the sender
            text = format_rows(block, 3, formatters(codes)).encode()
            proc.stdin.write(header(TEXT, len(text)) + text)
        else:
            data = array("d", block).tobytes()
            proc.stdin.write(header(RAW, len(data)) + data)
    cut = array("d", [9.0, 9.0, 1.0]).tobytes()
    proc.stdin.write(header(RAW, len(cut))[:5])  # the sender dies in the middle of a message
    proc.stdin.close()
    assert proc.wait(timeout=30) == 0
    expected = "".join(f"{r[0]!r},{int(r[1])},{int(r[2])}\n" for r in rows)
    assert path.read_text() == expected


def test_a_results_file_is_the_same_whichever_process_formats_each_block(tmp_path, blocks, monkeypatch):
    path = loop_system(tmp_path / "loop.ssd", blocks, stop=60.0, step=0.1)
    Execution(path, observers=output_observers(tmp_path / "inline")).run()
    turns = itertools.cycle([0, 1, 1, 0, 0, 0, 1])  # "the writer is behind" now and then
    monkeypatch.setattr(observers, "_unread", lambda fd: next(turns))
    recorders = output_observers(tmp_path / "shared", csv_process=True)
    for recorder in recorders:
        if isinstance(recorder, observers.CsvRecorder):
            recorder.block = 16  # many blocks: both kinds of message
    Execution(path, observers=recorders).run()
    inline = (tmp_path / "inline" / "results.csv").read_bytes()
    assert (tmp_path / "shared" / "results.csv").read_bytes() == inline and inline.count(b"\n") == 602
