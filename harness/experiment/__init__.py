"""The experiment layer: batches of trials, their records, tables, statistics, plots and video."""
