"""Reporting: report.md, sweep.md and their figures, from the analysis."""
