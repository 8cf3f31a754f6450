"""The Textual TUI: the only package that imports textual.

`app.GroundnavApp` polls a `session.Session` at 10 Hz for a frozen `views.Snapshot`;
`live.LiveSession` builds those from the ground-station core, tests use scripted ones.
Screens live in `screens/`, one widget per file in `widgets/`; editing logic
(`mission_edit`), the command line (`commands`) and the renderers are pure and tested
without a screen.
"""
