"""Test-run settings. ``TETHER_HYPOTHESIS_PROFILE=derandomize`` makes every
Hypothesis test draw the same examples on every run (make model-mutants
sets it, so that which check kills a mutant is the same each time)."""

import os

from hypothesis import settings

settings.register_profile("derandomize", derandomize=True, database=None)
if os.environ.get("TETHER_HYPOTHESIS_PROFILE"):
    settings.load_profile(os.environ["TETHER_HYPOTHESIS_PROFILE"])
