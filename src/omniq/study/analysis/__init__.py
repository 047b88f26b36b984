"""Measuring a study: statistics, scores, the smoothness summary and the analysis of its records."""
