"""What a run writes and shows: the run directory, tables and report, figures, replays and
clips."""
