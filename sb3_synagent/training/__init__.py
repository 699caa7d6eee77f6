"""Training runs: zoo-style hyperparameter files, run folders, the training driver."""
