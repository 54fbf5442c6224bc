"""The statistics of a study: datasets, the factorial model, the analysis and its plots."""
