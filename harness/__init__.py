"""The harness around the planner, in three rooms.

- `harness.flight`: one encounter flown: the JSBSim ownship, guidance, the mission, surveillance,
  the avoidance adapter, the closed loop (`harness.flight.run_encounter`), metrics and results;
- `harness.batch`: Monte Carlo batches: the runner, the executors (process pool, Dask), sweeps
  (they write the run directory, `reports.rundir`);
- `harness.cli`: the `wellclear` command, the only code that knows flags and exit codes.
"""
