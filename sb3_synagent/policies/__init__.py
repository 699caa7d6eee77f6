"""SB3 policies of the method: the centralised-value actor-critic (Stage I/II) and the
trajectory-conditioned cVAE actor (Stage III)."""

from sb3_synagent.policies.central_value import CentralValuePolicy, KeysExtractor
from sb3_synagent.policies.cvae import CVAEPolicy

__all__ = ["CVAEPolicy", "CentralValuePolicy", "KeysExtractor"]
