"""vehicle_sim: the simulated quadrotor world and the flight computer that flies in it.

`world/` is the physics and the sensors (truth lives here); `nav/`, `control/`,
`autopilot/` and `mavlink/` are the flight computer, which sees only the
sensor samples of `samples.py`.
"""

__version__ = "0.1.0"
