"""The Gymnasium environments of cricket-gym, one file each (registered by ``cricket_gym``)."""

from .gait_tune import CricketGaitTuneEnv
from .mode_switch import CricketModeSwitchEnv
from .stairs import CricketStairsEnv

__all__ = ["CricketGaitTuneEnv", "CricketModeSwitchEnv", "CricketStairsEnv"]
