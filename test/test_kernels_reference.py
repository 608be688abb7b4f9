"""The compiled kernels against the same source run as plain Python.

`kernels.py` is compiled with numba; with ``NUMBA_DISABLE_JIT=1`` numba leaves every
function as the Python it is written in, run by CPython and numpy. The cases in
`_kernel_cases.py` step nearly every branch of the kernels that the shipped scenarios
reach, all but the error returns (measured with a line trace of the uncompiled run: the net,
tether groups through rings, the implicit turn, the three drum modes with the torque and
rate limits and the ring stop, pay-out, reel-in and the split of long spans, contact of
nodes and tether capsules with cylinders, boxes and spheres, friction, the swept test, the
enclosure rays). Both runs must
give the same state to the bit at every 50th step: the arithmetic is the same IEEE double
arithmetic in the same order, so any difference is a kernel whose compiled meaning is not
its source's (a different rounding, an uninitialised read, an integer overflow, a typing
change). This check first found `_span_length`'s ``** 2``, which numpy rounds through
pow() and numba by a multiplication: a last-bit difference at step 747 of the capture case.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).parent
CASES = ("capture", "drive", "bench")


def _start(case: str, uncompiled: bool) -> subprocess.Popen:
    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    if uncompiled:
        env["NUMBA_DISABLE_JIT"] = "1"
    return subprocess.Popen([sys.executable, str(HERE / "_kernel_cases.py"), case],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=HERE.parent)


def _digests(proc: subprocess.Popen, what: str) -> list[str]:
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, f"{what} failed:\n{err[-3000:]}"
    return json.loads(out.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[list[str], list[str]]]:
    """Every case compiled and uncompiled; the slow uncompiled ones (about 40 s each) run
    side by side, the compiled ones after them."""
    slow = {case: _start(case, True) for case in CASES}
    got = {}
    for case in CASES:
        compiled = _digests(_start(case, False), f"{case} (compiled)")
        got[case] = (compiled, None)
    for case in CASES:
        got[case] = (got[case][0], _digests(slow[case], f"{case} (uncompiled)"))
    return got


@pytest.mark.parametrize("case", CASES)
def test_compiled_kernels_equal_their_python_source(runs, case):
    compiled, uncompiled = runs[case]
    assert len(compiled) == len(uncompiled) > 0
    differ = [k for k, (a, b) in enumerate(zip(compiled, uncompiled)) if a != b]
    assert not differ, (f"{case}: the compiled state first differs from the uncompiled one at "
                        f"sample {differ[0]} (every 50 steps), {len(differ)} of "
                        f"{len(compiled)} samples differ")
