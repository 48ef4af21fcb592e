"""The run directory: the one contract between the commands that write it and the readers.

    manifest.json      what made the directory (`manifest.Manifest`): the command kind, the
                       spec, the versions, the re-run command templates, the resumes
    parts/part-I-J.parquet   the rows of encounters I..J, every equipage (`schema.ROW_COLUMNS`)
    tracks/part-I-J.parquet  their 1 Hz tracks (`schema.TRACK_COLUMNS`), and each planning
                       cycle's avoidance waypoints as rows of object `schema.WAYPOINT_OBJECT`
    .lock              held (flock) by the one process writing the directory; it records who

Every file is written by `files.write_atomic`: a temporary file in the same folder, fsync,
rename (`os.replace`), fsync of the folder; permissions from the umask. A part's tracks are
written before the part: an encounter is stored exactly when a part holding it exists. Readers
refuse parts that hold one run twice.

The same directory can live in an object store (`files.Location`: an fsspec URL such as
s3://bucket/prefix). There an object is written whole by one PUT, and nothing is renamed, so
a part commits by a record of its own, written last:

    commits/part-I-J.json    {"part", "indices", "rows", "nmac", "writer"}: the part counts
                       only once this exists (and the part too); parts and tracks without it,
                       and records without their part, are ignored by every reader and deleted
                       by the next lock holder
    lock.json          the holder record (`locks.ObjectLock`), created only if absent (S3's
                       If-None-Match), renewed while held, stale once not renewed for the
                       staleness it states (`stale_after_s`)

The modules, one concept each, each importing only those above it here:

    errors     what can go wrong with a run directory (`RunDirError` and its kinds)
    files      the file names, the one atomic writer, `Location` (a folder or an fsspec prefix)
    schema     the row and track columns and their dtypes; `normalize_rows`
    manifest   manifest.json (`Manifest`, `Spec`, `Source`), the first format read too
    locks      one writer at a time (`RunDirLock`, `ObjectLock`, `claim`)
    commits    an object store's commit records of the parts
    parts      writing a part, reading the rows and tracks back, cleaning up after a kill
    scan       the rows read a few columns at a time (`PartScan`)
    store      `RunStore`: a batch's directory opened by its one writer
    sweepdir   a sweep directory's sweep.json

Nothing here imports the harness (no JSBSim, no flight code): the harness writes through it,
the reports read through it. This file imports nothing, so importing one module loads only it
and those it needs.
"""
