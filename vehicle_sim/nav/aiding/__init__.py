"""One module per aiding source (accel, mag, gps, flow, baro, range), each an object owning its state,
its start / continue conditions, its resets and its ``AidStatus``."""
