"""SB3 policies of the method: the centralised-value actor-critic (Stage I/II); the cVAE actor
arrives with Stage III."""

from sb3_synagent.policies.central_value import CentralValuePolicy, KeysExtractor

__all__ = ["CentralValuePolicy", "KeysExtractor"]
