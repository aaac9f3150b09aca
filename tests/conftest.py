"""Fixtures shared by the test modules of every task (tests/<task>/test_*.py).

Bodies are expensive to build (CasADi graphs of the 12-part body, ~1 s each), so each is
built once per test session.
"""

from __future__ import annotations

import signal
from pathlib import Path

import pytest

from dynamics.body3d import Body3D, BodyParams

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """tests/data: byte copies of the shared motion files (tests/data/README.md)."""
    return DATA


@pytest.fixture(scope="session")
def body() -> Body3D:
    """A male subject of 1.76 m and 80 kg with de Leva's segment lengths."""
    return Body3D(BodyParams(1.76, 80.0, "male"))


@pytest.fixture(scope="session")
def female_body() -> Body3D:
    """A female subject of 1.65 m, 61 kg with some measured lengths (m) overriding de Leva."""
    lengths = {"thigh": 0.41, "shank": 0.39, "upper_arm": 0.29, "trunk": 0.55, "hip_width": 0.17}
    return Body3D(BodyParams(1.65, 61.0, "female", lengths))


@pytest.fixture(autouse=True)
def sigint_raises_keyboard_interrupt():
    """Every test runs with Python's own SIGINT handler (KeyboardInterrupt) and gets back the
    one it found, whatever an earlier test, fixture or the launching shell left:
    tests/smooth/test_smooth_interrupt.py failed in both -n 2 runs of the session (IPOPT ran on
    past the interrupt), as it does serially after a test that leaves SIGINT ignored."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    if before is not None:
        signal.signal(signal.SIGINT, before)
