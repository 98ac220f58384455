"""Closed-loop control of the robot on the stepping simulator (docs/control.md).

Controllers (:mod:`~pecfin.control.controllers`): :class:`PID` with anti-windup and saturation,
:class:`HeadingAutopilot` (differential stroke amplitude), :class:`SpeedController` (stroke
frequency), :class:`LineOfSight` way-point guidance in a :class:`Tank`; closing the loop
(:mod:`~pecfin.control.loop`): :func:`run_closed_loop`, :class:`HeadingHold`,
:class:`WaypointFollower`. The simulator itself is :class:`pecfin.solve.stepper.Simulator`,
re-exported here with its commands.
"""
from pecfin.solve.stepper import BatchSimulator, Hold, Servo, Simulator, Stroke
from pecfin.control.controllers import (PID, HeadingAutopilot, LineOfSight, SpeedController,
                                        Tank, differential, wrap)
from pecfin.control.loop import (ClosedLoopResult, ControllerError, HeadingHold,
                                 WaypointFollower, run_closed_loop)

__all__ = ["BatchSimulator", "ClosedLoopResult", "ControllerError", "HeadingAutopilot",
           "HeadingHold", "Hold", "LineOfSight", "PID", "Servo", "Simulator", "SpeedController",
           "Stroke", "Tank", "WaypointFollower", "differential", "run_closed_loop", "wrap"]
