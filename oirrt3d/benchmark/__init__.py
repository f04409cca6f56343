"""Scripted scene benchmarks: configuration, runs, the results database and reports."""
