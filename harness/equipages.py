"""The equipage names, apart from the planners (importing harness.flight loads JSBSim; the
CLI's help and argument checks need only the names)."""

EQUIPAGES = ("none", "local-level", "local-level-wc", "mvp", "bands")
