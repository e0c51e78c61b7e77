"""The viewer's layout of a recording (its blueprint) and the top view's legend; part of
`gaplan_mj.output.recording`, the one place that speaks rerun.

What a person sees on opening the file decides the layout:

* **The active timeline is ``sim_time``** (the time panel's, when the run drove), and
  every panel reads on it. The GA's curves live on ``generation``, but they are logged
  on ``sim_time`` as well, at negative times — the planning drawn over the second
  before the drive starts at 0 (a display span, not the planner's wall time, which
  would make two runs of one seed give different recordings) — and each GA plot shows
  ``sim_time`` only up to 0, so its axes fit the GA and not the drive. The pinned rerun (0.41) cannot bind a
  view to a timeline of its own: a view's visible time range is per timeline, which is
  what makes this work on both (on ``generation`` the range does not apply).
* **A second 3-D view follows the robot**: its origin is ``/world/robot``, so the view
  is in the robot's frame and the robot stays in the middle, seen from 1.4 m behind and
  1 m up, its body, heading arrow, sonar ring and the planned path on the floor
  readable at the default zoom. (``EyeControls3D.tracking_entity`` only turns a fixed
  eye towards the robot, which from across a 30 m depot is a speck.) The other 3-D view
  shows the whole scene.
* The blueprint and selection panels start collapsed: the views get the screen.
"""

from __future__ import annotations

import numpy as np
import rerun.blueprint as rrb

#: what each colour of the top view is (a document beside the plots)
LEGEND = """# Top view

| colour | what |
| --- | --- |
| black / grey / white | occupied / unknown / free cells of the map |
| green dot, red dot | start, goal |
| light blue lines | the routes the GA is seeded from |
| grey, faint | the GA's population (timeline `generation`) |
| orange | the best individual of each generation |
| magenta | the best control polygon and its waypoints |
| blue | the smoothed B-spline path handed to the robot |
| red disc and arrow, red trail | the robot as it truly is (MuJoCo), its heading, where it has been |
| yellow dots | the pose from the wheel encoders alone (odometry) |
| dark blue dots | the localised estimate (sonar EKF) |
| cyan | the ghost: where the minimum-time profile says the robot should be |
| yellow lines, yellow wedges | the eight sonar rays to their echoes (5 m: no echo), and their 30° cones |
| teal lines | a path replanned mid-run |
| purple discs and trails | people walking (`world.walkers`) |
| orange boxes | things in the world the map does not hold |
| red outlines, red cells | forbidden lines and areas of the map |
"""


def blueprint(*, drive: bool = True, focus_xy_m=(0.0, 0.0)) -> rrb.Blueprint:
    """The layout. ``drive``: the run drives (``sim_time`` is the active timeline);
    ``focus_xy_m``: where the 3-D view starts looking (the start)."""
    trail_range = rrb.VisibleTimeRange("sim_time", start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative())
    top = rrb.Spatial2DView(
        name="Top view (cells)", origin="/top",
        overrides={"top/trail": rrb.VisibleTimeRanges([trail_range]), "top/trail_walkers": rrb.VisibleTimeRanges([trail_range])},
    )
    # the whole scene from above the start, and a chase view in the robot's own frame
    # (origin /world/robot: the robot stays put and the world turns round it)
    fx, fy = (float(v) for v in np.asarray(focus_xy_m, float)[:2])
    overview = rrb.Spatial3DView(name="MuJoCo scene (m)", origin="/world",
                                 eye_controls=rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=[fx - 3.0, fy - 3.0, 4.0],
                                                                look_target=[fx, fy, 0.0], eye_up=[0.0, 0.0, 1.0]))
    chase = rrb.Spatial3DView(name="Following the robot (m)", origin="/world/robot", contents="/world/**",
                              eye_controls=rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=[-1.4, -0.5, 1.0],
                                                             look_target=[0.4, 0.0, 0.0], eye_up=[0.0, 0.0, 1.0]))
    # the planning before the drive: on sim_time, the GA's plots end at 0
    planning = rrb.VisibleTimeRange("sim_time", start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.absolute(seconds=0.0))
    plan_plots = rrb.Vertical(
        # the best only: mean and worst carry the penalties of infeasible paths (1e7) and
        # would flatten it (they are in the recording, one click away in the streams)
        rrb.TimeSeriesView(name="Best fitness [cells] per generation", origin="/plots/fitness", contents="/plots/fitness/best",
                           time_ranges=[planning]),
        rrb.TimeSeriesView(name="Evaluations per generation", origin="/plots/evaluations", time_ranges=[planning]),
        rrb.TimeSeriesView(name="Population diversity [m]", origin="/plots/diversity", time_ranges=[planning]),
        name="GA",
    )
    sim_plots = rrb.Vertical(
        rrb.TimeSeriesView(name="Crosstrack [m] / heading error [rad]", origin="/plots/tracking"),
        rrb.TimeSeriesView(name="Wheel speed command vs encoder [rad/s]", origin="/plots/wheels"),
        rrb.TimeSeriesView(name="Sonar ranges [m]", origin="/plots/sonar"),
        name="Drive",
    )
    docs = rrb.Tabs(
        rrb.TextDocumentView(name="Legend", origin="/legend"),
        rrb.TextDocumentView(name="Summary", origin="/summary"),
        rrb.TextDocumentView(name="Resolved config", origin="/config/resolved"),
        rrb.TextDocumentView(name="Scenario file", origin="/config/scenario"),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(top, rrb.Horizontal(overview, chase), row_shares=[3, 2]),
            rrb.Vertical(rrb.Horizontal(plan_plots, sim_plots), docs, row_shares=[3, 1]),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="expanded", timeline="sim_time" if drive else "generation"),
    )
