"""The world: quadrotor physics, wind and sensor models, the truth the flight computer cannot see.

Entry point: `vehicle_sim.world.world.World` (its module docstring states the API).
`scripted.py` is a truth-fed flyer for tests and demos; nothing in nav/, control/,
autopilot/ or mavlink/ imports this package.
"""
