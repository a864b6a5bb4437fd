"""Independent array computations run side by side.

The model's large numpy operations release the interpreter's lock, so two
independent passes over a frame (a reference and a float variant, two angle
fields) share the machine's cores. Results are the same integers and floats
as one after the other: each pass is a pure function of its inputs.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

__all__ = ["WORKERS", "MIN_VALUES", "concurrently", "concurrently_by_key"]

#: threads at most: the machine's cores
WORKERS = max(1, os.cpu_count() or 1)


#: below so many values a pass, threads cost more than they save
MIN_VALUES = 50_000


def concurrently(*passes: Callable[[], object], values: int = MIN_VALUES) -> list:
    """Call each of ``passes`` (no arguments) and return their results in
    order, on up to :data:`WORKERS` threads where each pass handles
    ``values`` values or more (else one after the other). An exception in
    a pass is raised here, after the others have finished."""
    if WORKERS == 1 or len(passes) < 2 or values < MIN_VALUES:
        return [p() for p in passes]
    with ThreadPoolExecutor(max_workers=min(WORKERS, len(passes))) as pool:
        futures = [pool.submit(p) for p in passes]
        return [f.result() for f in futures]


def concurrently_by_key(fn: Callable, args: dict, values: int = MIN_VALUES) -> dict:
    """``{key: fn(*args[key])}``, the calls run as :func:`concurrently`."""
    results = concurrently(*(lambda a=a: fn(*a) for a in args.values()), values=values)
    return dict(zip(args, results, strict=True))
