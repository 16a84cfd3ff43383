"""The Rerun recordings of the project: the one owner of the ``.rrd`` format (writer and reader).

- :mod:`~sims.recording.writer`: :class:`~sims.recording.writer.RrdWriter`, the one writer of
  ``.rrd`` files (lock, no silent overwrite, bounded flushes, verification after the last flush);
  the episode recorder and the trial recording both write through it;
- :mod:`~sims.recording.layout`: entity paths and the block sidecar's name, shared by both sides;
- :mod:`~sims.recording.recorder`: the episode recorder (time series, transition rows, metadata);
- :mod:`~sims.recording.geometry`: MuJoCo geoms as Rerun archetypes (the 3D arm);
- :mod:`~sims.recording.blueprint`: the viewer layout of an episode;
- :mod:`~sims.recording.guard`: :class:`~sims.recording.guard.RecordingError`, no silent overwrite,
  write failures in a user's words;
- :mod:`~sims.recording.lock`: one exclusive writer lock on a path (writer, campaign folder);
- :mod:`~sims.recording.native_log`: Rerun's Rust log lines kept off the terminal while the project
  talks to Rerun (the environment is never changed);
- :mod:`~sims.recording.framing`: Rerun's RRD framing walked without Rerun (whole, no footer, torn);
- :mod:`~sims.recording.reader`: :func:`~sims.recording.reader.load_transitions`, recordings and
  tables into one transitions table, never silently short; :func:`~sims.recording.reader.read_store`
  for any recording.
"""
