"""One PlanGrasp goal through the core: the path planner_node and the batch engine share."""

from dataclasses import dataclass, replace
import time

from icub_hand_description import HandDescription
import numpy as np

from icub_grasp_planner import conversions
from icub_grasp_planner.objects import ObjectModel
from icub_grasp_planner.optimiser import plan, PlannerConfig, PlanResult
from icub_grasp_planner.piope import sample_offsets
from icub_grasp_planner.reach import reach_shortfall
from icub_grasp_planner.touch_sim import quaternion_matrix, TouchSimulator


@dataclass(frozen=True)
class GoalPlan:
    """A validated goal planned: the core's result (None if refused) and its inputs.

    required_piope (3,) m; position (3,) m and rotation (3, 3) of the object in the
    palm frame; grasp_points (F, 3) m in the object frame, in the hand's finger order.
    """

    result: PlanResult | None
    refusal: str                # why it was not planned: the object is out of reach
    required_piope: np.ndarray
    model: ObjectModel
    position: np.ndarray
    rotation: np.ndarray
    simulator: TouchSimulator
    grasp_points: np.ndarray
    config: PlannerConfig


def plan_goal(hand: HandDescription, goal, config: PlannerConfig, resolution: float,
              started: float, should_stop=lambda: False, on_progress=lambda p: None
              ) -> GoalPlan:
    """Plan a validated PlanGrasp goal with config at PIOPE spacing resolution (m).

    The budget counts from started (time.monotonic() at the goal's start), so that
    validation and set-up spend it too.
    """
    e_r = conversions.goal_piope(goal)
    model = conversions.object_model(goal)
    position, quaternion = conversions.pose_of(goal)
    rotation = quaternion_matrix(quaternion)
    simulator = TouchSimulator(hand, model, position, rotation, config.touch)
    grasp_points = conversions.grasp_points_in_order(goal, hand.finger_names)
    shortfall = reach_shortfall(simulator.chains, model, position, rotation, e_r)
    result = None
    if shortfall is None:
        offsets = sample_offsets(e_r, resolution)
        config = replace(config, time_budget=max(
            0.0, config.time_budget - (time.monotonic() - started)))
        result = plan(hand, simulator, grasp_points, offsets, config, should_stop=should_stop,
                      on_progress=on_progress)
    return GoalPlan(result, str(shortfall or ''), e_r, model, position, rotation, simulator,
                    grasp_points, config)
