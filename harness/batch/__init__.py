"""Monte Carlo batches: the runner (seeds, chunks, rows), the executors that fly them (a local
process pool or Dask), the run directory's contract (`rundir`: manifest, rows, parts, the one
atomic writer, the lock), the run store that keeps what is done, and the errors they raise."""
