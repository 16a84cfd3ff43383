"""The study runtime: what every study (campaign, trial, replication, sensitivity) shares, one idea per module.

- :mod:`~sims.runtime.files`: content digests, regular files only, outputs published atomically;
- :mod:`~sims.runtime.store`: the result store (one result file per task, the manifest, digests);
- :mod:`~sims.runtime.directory`: one study per directory (a lock), its manifest checked on resume
  (the config and the content digest of every input);
- :mod:`~sims.runtime.tasks`: running tasks lazily on any executor, with retry and resume;
- :mod:`~sims.runtime.study`: :func:`~sims.runtime.study.run_study`, one study's run from opening
  its directory to its finished tasks (the trial, the replication and the sensitivity study);
- :mod:`~sims.runtime.executors`: a local process pool or a Dask cluster, quiet on faults;
- :mod:`~sims.runtime.signals`: Ctrl-C and SIGTERM end a study at once, finished tasks kept.

Nothing here knows what a task computes: a study (:mod:`sims.campaign`, :mod:`sims.trial`) is a
short driver that derives its tasks, runs them here and writes its report. Each option's rule
(block duration, counts, rests, seeds, paths, scheduler address) is :mod:`sims.options`, on the bottom
floor, as the episode's config checks its fields with the same rules (:mod:`sims.layers`).
"""

from __future__ import annotations
