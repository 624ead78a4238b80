"""Example fin controllers: control laws as plain objects (:mod:`.laws`) and thin rclpy nodes around them."""

from flutter_ros.controllers.laws import (
    ControlLaw,
    FinMeasurement,
    FreeplayPreload,
    LcoSuppressor,
    PdHold,
    ZeroOffset,
    clip,
)

__all__ = ["ControlLaw", "FinMeasurement", "FreeplayPreload", "LcoSuppressor", "PdHold", "ZeroOffset", "clip"]
