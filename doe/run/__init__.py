"""Running a study: jobs and their folders, workers, pools, locks, progress, confirmation."""
