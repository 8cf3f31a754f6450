"""Guidance and control (paper fig. 2), flown on the navigation solution.

- `guidance`: the autopilot's `Goal` -> a smooth setpoint with feed-forward (50 Hz).
- `position`: position PI + velocity PID -> thrust vector -> attitude setpoint (50 Hz).
- `attitude`: angle PID -> rate PD -> `mixer` (quad X, roll/pitch before yaw) (250 Hz).
- `controller`: the cascade's state and buffers; `gains`, `vehicle`: its constants.
- `bench`: the closed-loop speed figures for `vehicle-sim bench`.
"""
