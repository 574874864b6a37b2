"""Reporting on runs: tables, plots, reports, baselines, score history, published numbers.

Modules: :mod:`~benchmarks.reporting.tables` (Table 1, summaries, map
agreement), :mod:`~benchmarks.reporting.plots` (metric figures),
:mod:`~benchmarks.reporting.report` and
:mod:`~benchmarks.reporting.robustness_report` (``index.md``; their shared
header and failure list in :mod:`~benchmarks.reporting.report_sections`),
:mod:`~benchmarks.reporting.compare` (baselines),
:mod:`~benchmarks.reporting.history` (the history of scores: the user's, or
the committed ``reports/history.csv`` when asked),
:mod:`~benchmarks.reporting.published` (the numbers in ``reference/``).
"""
