"""Jobs executed by workers: claiming runs, progress and heartbeats, recovery, the task bodies."""
