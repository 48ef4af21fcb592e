"""Monte Carlo batches: the runner (seeds, chunks, rows), the executors that fly them (a local
process pool or Dask) and the run store that keeps what is done."""
