"""Test-wide settings: on CI, property-based tests draw the same examples every run (no flaky landings);
locally they explore new examples each run. `terminal_sigint`: Ctrl-C as a terminal delivers it."""

import os
import signal

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def terminal_sigint():
    """SIGINT handled as in a terminal (Python's KeyboardInterrupt) for the test, whatever the test runner's process
    inherited: a shell without job control starts a background job with SIGINT ignored, and a child process
    inherits that. Yields a `preexec_fn` that gives a subprocess the default disposition too."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)
    finally:
        signal.signal(signal.SIGINT, previous)
