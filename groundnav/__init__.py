"""groundnav: a terminal MAVLink ground station (Textual TUI, CLI, telemetry logs)."""

__version__ = "0.1.0"
