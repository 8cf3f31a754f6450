"""The TUI's screens: fly, plan, health, params, plus the modal dialogs."""
