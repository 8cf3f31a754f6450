"""The local map: home, vehicle, its track, waypoints and their acceptance circles, the
geofence (green keep-in, red keep-out) and rally points, in braille; a breach marks the vehicle."""

from __future__ import annotations

import math
from dataclasses import replace

from rich.text import Text
from textual.reactive import reactive
from textual.widget import Widget

from groundnav.ui.braille import Canvas
from groundnav.ui.views import MapView, quantized

#: A character cell is about twice as tall as wide: dots per metre are kept equal on both axes.
_MIN_SPAN_M = 20.0


#: Fence outline colour by zone kind (inclusion True).
_FENCE_COLOUR = {True: "green", False: "red"}


def map_text(view: MapView, width_cells: int, height_cells: int) -> Text:
    """Render a map view as styled braille text, north up, scaled to fit everything.

    Args:
        view: The map content, metres north/east of home.
        width_cells: Columns available.
        height_cells: Rows available (one is used for the scale line).
    """
    rows = max(2, height_cells - 1)
    canvas = Canvas(max(4, width_cells), rows)
    points = [(0.0, 0.0), *view.track_ne_m, *view.waypoints_ne_m, *view.rally_ne_m]
    points += [v for _, vertices in view.fence_polygons_ne_m for v in vertices]
    for _, n, e, r in view.fence_circles_ne_m:  # a circle's extent: its four extreme points
        points += [(n - r, e), (n + r, e), (n, e - r), (n, e + r)]
    if view.vehicle_ne_m is not None:
        points.append(view.vehicle_ne_m)
    finite = [(n, e) for n, e in points if math.isfinite(n) and math.isfinite(e)]
    radius = max(view.acceptance_radius_m, default=0.0)
    n_lo = min(n for n, _ in finite) - radius
    n_hi = max(n for n, _ in finite) + radius
    e_lo = min(e for _, e in finite) - radius
    e_hi = max(e for _, e in finite) + radius
    span_n = max(n_hi - n_lo, _MIN_SPAN_M)
    span_e = max(e_hi - e_lo, _MIN_SPAN_M)
    # Braille dots are square enough (2 wide, 4 tall per 1:2 cell): one scale for both axes.
    scale = 0.9 * min(canvas.width_dots / span_e, canvas.height_dots / span_n)  # dots per metre
    n_mid, e_mid = (n_lo + n_hi) / 2, (e_lo + e_hi) / 2

    def to_dot(ne: tuple[float, float]) -> tuple[float, float]:
        return (canvas.width_dots / 2 + (ne[1] - e_mid) * scale, canvas.height_dots / 2 - (ne[0] - n_mid) * scale)

    for inclusion, vertices in view.fence_polygons_ne_m:
        canvas.polyline([to_dot(p) for p in (*vertices, vertices[0])], _FENCE_COLOUR[inclusion])
    for inclusion, n, e, r in view.fence_circles_ne_m:
        x, y = to_dot((n, e))
        canvas.circle(x, y, r * scale, r * scale, _FENCE_COLOUR[inclusion])
    if len(view.waypoints_ne_m) > 1:
        canvas.polyline([to_dot(p) for p in view.waypoints_ne_m], "grey50")
    for i, wp in enumerate(view.waypoints_ne_m):
        r_m = view.acceptance_radius_m[i] if i < len(view.acceptance_radius_m) else 0.0
        x, y = to_dot(wp)
        colour = "bold magenta" if i == view.current_wp else "cyan"
        canvas.circle(x, y, r_m * scale, r_m * scale, colour)
    if view.track_ne_m:
        canvas.polyline([to_dot(p) for p in view.track_ne_m], "yellow")
    for i, wp in enumerate(view.waypoints_ne_m):
        x, y = to_dot(wp)
        canvas.text(int(x // 2), int(y // 4), str(i + 1), "bold magenta" if i == view.current_wp else "bold cyan")
    for ne in view.rally_ne_m:
        x, y = to_dot(ne)
        canvas.text(int(x // 2), int(y // 4), "R", "bold yellow")
    hx, hy = to_dot((0.0, 0.0))
    canvas.text(int(hx // 2), int(hy // 4), "H", "bold green")
    if view.vehicle_ne_m is not None and all(math.isfinite(v) for v in view.vehicle_ne_m):
        vx, vy = to_dot(view.vehicle_ne_m)
        arrows = "^>v<"  # north, east, south, west
        heading_deg = math.degrees(view.heading_rad)
        # no heading yet (position before any ATTITUDE, or the followed estimator's went stale): a dot
        arrow = arrows[int(((heading_deg % 360) + 45) // 90) % 4] if math.isfinite(heading_deg) else "o"
        marker = ("!", "bold yellow on red") if view.fence_breached else (arrow, "bold white on red")
        canvas.text(int(vx // 2), int(vy // 4), *marker)
    out = Text(no_wrap=True)
    for row in canvas.runs():
        for run, colour in row:
            out.append(run, colour or "")
        out.append("\n")
    metres_per_cell = 2 / scale
    if view.fence_breached:
        out.append("FENCE BREACH", "bold white on red")
        out.append(" ")
    legend = f"N up  1 cell = {metres_per_cell:.1f} m  H home  ^ vehicle  1..n waypoints"
    if view.fence_polygons_ne_m or view.fence_circles_ne_m:
        legend += "  fence: green keep in, red keep out"
    if view.rally_ne_m:
        legend += "  R rally"
    out.append(legend, "dim")
    return out


class LocalMap(Widget):
    """Braille map of the flight around home."""

    DEFAULT_CSS = """
    LocalMap { height: 1fr; min-height: 8; }
    """

    view: reactive[MapView] = reactive(MapView)

    def validate_view(self, view: MapView) -> MapView:
        """Vehicle position to 0.1 m and heading to 1 degree: hovering noise repaints nothing."""
        vehicle = None if view.vehicle_ne_m is None else (quantized(view.vehicle_ne_m[0], 1), quantized(view.vehicle_ne_m[1], 1))
        return replace(view, vehicle_ne_m=vehicle, heading_rad=math.radians(quantized(math.degrees(view.heading_rad), 0)))

    def render(self) -> Text:
        """Draw the map to fit the widget."""
        return map_text(self.view, self.size.width, self.size.height)
