"""The TUI's widgets, one per file: each a view of frozen data set by the app's poll."""
