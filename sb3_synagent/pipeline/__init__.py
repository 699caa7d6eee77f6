"""Stage drivers: each stage's runs in order, resumable, with its evaluation tables."""
