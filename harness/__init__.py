"""Flying encounters: the JSBSim ownship, guidance, intruders, the closed loop, batches, the CLI."""
