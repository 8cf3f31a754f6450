"""The vehicle side of MAVLink: a PX4-compatible endpoint, one module per microservice.

- ``wire``: MAVLink 2 framing (the only pymavlink importer on the vehicle side).
- ``transport``: UDP/TCP links from ``udpout:``/``udpin:``/``tcpin:`` URLs.
- ``vehicle``: the narrow interface to the flight computer (snapshot, commands,
  mission store, parameters); ``flight`` adapts the closed-loop simulation to it.
- microservices, sans-IO: ``heartbeat``, ``identity`` (AUTOPILOT_VERSION),
  ``timesync`` (TIMESYNC, PING), ``streams`` + ``telemetry`` (default rates,
  SET_MESSAGE_INTERVAL), ``commands``, ``mission``, ``params``, ``statustext``.
- ``endpoint``: all of them behind one object; ``boot``: MAV_STATE_BOOT
  heartbeats while the vehicle is built; ``runner``: the real-time loop;
  ``bench``: the `vehicle-sim bench` figures.
"""
