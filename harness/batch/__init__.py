"""Monte Carlo batches: the runner (seeds, chunks, rows), the executors that fly them (a local
process pool or Dask), the cluster's TLS security, sweeps, and the executors' errors. The run
directory they write (manifest, rows, parts, the one atomic writer, the lock, the run store) is
`reports.rundir`."""
