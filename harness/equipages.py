"""Names the command line needs without importing the planners (importing harness.flight
loads JSBSim; `wellclear --help` and the argument checks need only the names): the equipages
and the shipped loop configs (harness/flight/configs/NAME.toml)."""

EQUIPAGES = ("none", "local-level", "local-level-wc", "mvp", "bands")
SHIPPED_CONFIGS = ("truth", "noisy-adsb", "radar-short-range")
