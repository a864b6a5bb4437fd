"""The stimulus and response files that RTL simulators outside Python read
and write: the Verilator harness (``harness.cpp``) and the cocotb bench
(:mod:`arcshade.sim.cocotb_bench`).

Both files start with the same 24-byte little-endian header::

    magic  b"ARCS"
    kind   u32   1: stimulus, 2: response
    bits   u32   payload width of a record
    count  u32   records
    cycles u64   response: cycles simulated (stimulus: 0)

A stimulus then holds ``count`` records of ``ceil(bits / 8)`` bytes each
(the payload's bit pattern, little-endian); a response holds ``count`` u32
cycles (the cycle of each output transfer) followed by ``count`` records.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from arcshade.hdl.records import pack, unpack_bytes

__all__ = ["Response", "write_stimulus", "read_stimulus", "write_response", "read_response"]

HEADER = np.dtype([("magic", "S4"), ("kind", "<u4"), ("bits", "<u4"), ("count", "<u4"),
                   ("cycles", "<u8")])
STIMULUS, RESPONSE = 1, 2


@dataclass
class Response:
    """What a simulator produced: ``cycles`` (N,) int64, the cycle of each
    output transfer; ``records`` (N, B) uint8; ``total`` the cycles simulated;
    ``seconds`` the wall time of the simulation alone."""

    cycles: np.ndarray
    records: np.ndarray
    total: int
    seconds: float = 0.0  # the simulator's own run time, where measured

    def fields(self, layout) -> dict:
        """The records' scalar fields, ``{name: (N,) int64}``."""
        return unpack_bytes(layout, self.records)


def _nbytes(bits: int) -> int:
    return (bits + 7) // 8


def _header(kind, bits, count, cycles=0) -> bytes:
    return np.array([(b"ARCS", kind, bits, count, cycles)], dtype=HEADER).tobytes()


def _read_header(path: Path, blob: bytes, kind: int):
    if len(blob) < HEADER.itemsize:
        raise ValueError(f"{path}: truncated header")
    h = np.frombuffer(blob[:HEADER.itemsize], dtype=HEADER)[0]
    if h["magic"] != b"ARCS" or int(h["kind"]) != kind:
        raise ValueError(f"{path}: not an arcshade {'stimulus' if kind == 1 else 'response'}")
    return int(h["bits"]), int(h["count"]), int(h["cycles"])


def write_stimulus(path: Path, layout, records: list[dict]) -> None:
    """Pack ``records`` (values for :func:`~arcshade.hdl.records.pack`) in ``layout``."""
    bits = layout.size
    n = _nbytes(bits)
    body = b"".join(pack(layout, r).to_bytes(n, "little") for r in records)
    Path(path).write_bytes(_header(STIMULUS, bits, len(records)) + body)


def read_stimulus(path: Path) -> tuple[int, list[int]]:
    """``(bits, words)``: the payload width and each record as an int."""
    blob = Path(path).read_bytes()
    bits, count, _ = _read_header(path, blob, STIMULUS)
    n = _nbytes(bits)
    body = blob[HEADER.itemsize:]
    if len(body) != count * n:
        raise ValueError(f"{path}: {len(body)} bytes of records, expected {count * n}")
    return bits, [int.from_bytes(body[k * n:(k + 1) * n], "little") for k in range(count)]


def write_response(path: Path, bits: int, cycles: list[int], words: list[int],
                   total: int) -> None:
    n = _nbytes(bits)
    body = np.asarray(cycles, dtype="<u4").tobytes() + b"".join(
        w.to_bytes(n, "little") for w in words)
    Path(path).write_bytes(_header(RESPONSE, bits, len(words), total) + body)


def read_response(path: Path, bits: int) -> Response:
    """Read a response whose records are ``bits`` wide (checked)."""
    blob = Path(path).read_bytes()
    got, count, total = _read_header(path, blob, RESPONSE)
    if got != bits:
        raise ValueError(f"{path}: records are {got} bits, expected {bits}")
    n = _nbytes(bits)
    h = HEADER.itemsize
    if len(blob) != h + count * (4 + n):
        raise ValueError(f"{path}: truncated ({len(blob)} bytes for {count} records)")
    cycles = np.frombuffer(blob, dtype="<u4", count=count, offset=h).astype(np.int64)
    records = np.frombuffer(blob, dtype=np.uint8, count=count * n,
                            offset=h + 4 * count).reshape(count, n)
    return Response(cycles, records, total)
