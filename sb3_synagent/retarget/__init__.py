"""Interaction-preserving retargeting: bridge body and shape fitting, the Interact Mesh
solver, smoothing and the quality report. Imports no RL code."""
