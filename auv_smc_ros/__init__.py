"""auv_smc_ros: sliding-mode DP and way-point tracking of underactuated AUVs."""

__version__ = '0.1.0'
