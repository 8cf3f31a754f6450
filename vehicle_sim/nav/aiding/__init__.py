"""One module per aiding source (accel, mag, gps, flow, baro), each returning an ``AidStatus``."""
