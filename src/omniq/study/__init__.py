"""The study: jobs (variant x seed), statistics, smoothness, analysis, tables, figures, report and
`reproduce`. Imports every layer below it; only `cli` imports it."""
