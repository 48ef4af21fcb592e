"""Test-wide settings.

Hypothesis runs derandomized, so that the suite is as deterministic as the code it tests: the
same commit gives the same examples on every machine and in CI. To explore new examples, run
`pytest --hypothesis-profile=explore` (random, more examples); keep any failure it finds as an
explicit `@example`.
"""

from hypothesis import settings

settings.register_profile("default", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, max_examples=500, print_blob=True)
settings.load_profile("default")
