"""Observation, reward and termination terms: pure functions of arrays, composed by name."""
