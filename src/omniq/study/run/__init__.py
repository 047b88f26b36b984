"""Running jobs: the job store, the engine (local worker processes or Ray) and one job's execution."""
