"""Sensor error models, one module each: imu, mag, gps, baro, flow, rangefinder, power.

Each has a frozen config dataclass (units in the names), a packer of its kernel
constants, a per-run state drawn from its own generator, and a numba kernel with
the measurement equation, which `vehicle_sim.world.engine` calls at the sensor rate.
"""
