"""Test-wide settings: on CI, property-based tests draw the same examples every run (no flaky landings);
locally they explore new examples each run."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
