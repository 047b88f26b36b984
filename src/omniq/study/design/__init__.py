"""Designing a study: the variants, `StudyConfig` and `SweepSpec`, which build the JobSpecs to run."""
