"""`vehicle-sim companion`: the navigation filter live beside a real autopilot (or on its tlog)."""
