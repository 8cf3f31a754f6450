"""Shipped scenario files (TOML) for `vehicle_sim.scenario.load_scenario`."""
