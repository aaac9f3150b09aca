"""Batches: one task (``contact``, ``smooth`` or ``track``) over many clips, resumable,
on local processes or a Dask cluster.

``python -m problems.batch TASK 'GLOB' --out DIR [--workers N] [--scheduler ADDR] [-- OPTIONS]``
runs the task's own command-line code path (``main(argv)`` of the task CLI, in the worker
process, with ``OPTIONS`` passed through) once per clip matched by ``GLOB``:

* :mod:`problems.batch.tasks`: the task table and :func:`~problems.batch.tasks.run_clip`, the
  unit of work (runs one clip in a private temporary directory and returns its exit status,
  reason, headline number, log and the bytes of every file it wrote);
* :mod:`problems.batch.table`: the status table ``DIR/status.csv``, one row appended (and
  fsync'ed) per finished clip, read back on start so a rerun skips finished clips;
* :mod:`problems.batch.backends`: where the clips run (this process, spawned local
  processes, or ``dask.distributed`` workers) and the progress bar;
* :mod:`problems.batch.summary`: the summary figure (PDF + 300-dpi PNG);
* :mod:`problems.batch.cli`: the command.

Only the coordinating process writes into ``DIR``, every file atomically (temporary file
+ rename) and the status row last, so an interrupted batch (Ctrl-C, SIGKILL, a lost
worker) leaves finished clips complete and recorded and nothing half-written.
"""
