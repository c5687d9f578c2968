"""The two ways a task's one plan is drawn: the nominal plan and the completer's.

Each task has one planner (``GloveboxTask.plan``: the scene and a :class:`PlanStyle` in, the
waypoints out). The task's nominal plan, followed by the simulated operators and by data 1's
autonomous runs, is that planner in :data:`NOMINAL_STYLE` on the scene as it is; the completer
(``agents.autocomplete``) calls it in :data:`COMPLETER_STYLE` on the scene it sees. A style holds
everything in which the two differ: whether the plan looks at what is already done, the pace
(holds at the keyframes) and a person's habits. ``tests/test_plans.py`` pins the exact
difference per task. Both are kept as they are: the recorded trials and the fidelity checks
measured on them rest on the nominal plan, the handover and effort results on the completer's.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlanStyle:
    """How a task's planner draws its plan.

    Attributes:
        from_scene: plan only what is left, from where the TCP is: no grasp of an object already
            held (a re-grasp of one that was dropped), no reorientation when the tool already
            points down, straight down when already above a grasp or place point, up first when
            low; the survey rings start at the station nearest the probe, the grid raster at the
            rows and row ends nearer the detector and skips the cells already covered. False:
            the whole task as from its start, whatever the arm has done; only the objects' poses
            (and the task's place point and grid) are read.
        pause_s: hold at the keyframes of a move: the tool turned down, above a grasp or place
            point, at the port mouth's stand-off, after letting go [s].
        settle_s: hold on a grasp point before closing the gripper [s].
        align_s: hold above the probe holder before lowering the probe into it [s].
        hold_lift: a pick that ends its task (post_in, grasp_sensor) holds the lifted object for
            the task's hold time (0.5 s, 0.3 s) before the task is done; False: the lift's own
            0.2 s, as any lift.
        insert_tolerance_m: arrival tolerance lowering the probe into its holder [m].
        port_setback: approach the canister on the port tray from the port mouth's stand-off
            inside the box (post_in), as every plan leaves the port in post_out; False: from
            straight above it.
        low_approach: come down to a lower height before the last descent than the one the
            plan leaves at (post_out 0.30 m above the canister on the floor, not its 0.36 m
            lift height; place_floor 0.25 m, not its 0.28 m retreat).
        survey_over_centre: radiation_survey: bring the probe over the canister's centre before
            the rings and park it there after them.
        sweep_grid_rows: grid_survey: sweep each row from end to end without stopping; False:
            stop over each cell for a full reading.
        ring_direction: radiation_survey: +1 the first ring anticlockwise seen from above, -1
            clockwise (a person's choice; both styles +1).
        rings_bottom_up: radiation_survey: the lowest ring first (a person's choice).
        ring_lift_m: radiation_survey: every ring this much higher [m] (a person's choice).
    """

    from_scene: bool
    pause_s: float
    settle_s: float
    align_s: float
    hold_lift: bool
    insert_tolerance_m: float
    port_setback: bool
    low_approach: bool
    survey_over_centre: bool
    sweep_grid_rows: bool
    ring_direction: float = 1.0
    rings_bottom_up: bool = False
    ring_lift_m: float = 0.0


#: The nominal plan (``Task.nominal_plan``): the whole task as from its start, at a person's
#: pace, with a person's habits; the simulated operators and data 1's autonomous runs follow it.
NOMINAL_STYLE = PlanStyle(
    from_scene=False,
    pause_s=0.2,
    settle_s=0.3,
    align_s=0.3,
    hold_lift=True,
    insert_tolerance_m=0.004,
    port_setback=True,
    low_approach=True,
    survey_over_centre=True,
    sweep_grid_rows=True,
)

#: The completer's plan: the rest of the task from the scene as it is, holding only where the
#: task needs it (the grip, the set-down, a reading over each grid cell).
COMPLETER_STYLE = PlanStyle(
    from_scene=True,
    pause_s=0.0,
    settle_s=0.2,
    align_s=0.0,
    hold_lift=False,
    insert_tolerance_m=0.005,
    port_setback=False,
    low_approach=False,
    survey_over_centre=False,
    sweep_grid_rows=False,
)
