"""Send a PlanGrasp goal for a preset object or a mesh file and print the result.

Example: plan_client --object cube --localisation 0.003 0.002 0.0025
"""

import argparse
import sys

from icub_grasp_interfaces.action import PlanGrasp
import rclpy
from rclpy.action import ActionClient
from rclpy.node import Node

from icub_grasp_planner import conversions
from icub_grasp_planner.objects import load_mesh_file, preset, PRESET_NAMES, GRASP_ORIENTATION


def parse(argv):
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description='Send a PlanGrasp goal to /plan_grasp.')
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--object', choices=PRESET_NAMES, help='a preset object')
    source.add_argument('--mesh', help='a mesh file (m), needs --grasp-points and --position')
    parser.add_argument('--grasp-points', type=float, nargs=9, metavar='XYZ',
                        help='thumb, index, middle grasp points, object frame, m')
    parser.add_argument('--position', type=float, nargs=3, help='object centre, palm frame, m')
    parser.add_argument('--localisation', type=float, nargs=3, default=[0.0] * 3,
                        help='e_l half-widths, m')
    parser.add_argument('--position-control', type=float, nargs=3, default=[0.0] * 3,
                        help='e_p half-widths, m')
    parser.add_argument('--required-piope', type=float, nargs=3,
                        help="e_r half-widths, m (default: the preset's, or e_l + e_p)")
    parser.add_argument('--resolution', type=float, default=0.0, help='PIOPE grid, m')
    parser.add_argument('--time-budget', type=float, default=0.0, help='s')
    parser.add_argument('--seed', type=int, default=-1)
    parser.add_argument('--timeout', type=float, default=60.0, help='s to wait for the result')
    args = parser.parse_args(argv)
    if args.mesh and (args.grasp_points is None or args.position is None):
        parser.error('--mesh needs --grasp-points and --position')
    return args


def build_goal(args) -> PlanGrasp.Goal:
    """The goal the arguments describe."""
    uncertain = any(args.localisation) or any(args.position_control)
    if args.object:
        required = args.required_piope or ((0.0,) * 3 if uncertain else None)
        return conversions.goal_from_preset(
            preset(args.object), args.localisation, args.position_control, required,
            args.resolution, args.time_budget, args.seed, args.position)
    vertices, triangles = load_mesh_file(args.mesh)
    points = [args.grasp_points[i:i + 3] for i in (0, 3, 6)]
    return conversions.goal_from_geometry(
        vertices, triangles, ('thumb', 'index', 'middle'), points, args.position,
        GRASP_ORIENTATION, args.localisation, args.position_control,
        args.required_piope or (0.0, 0.0, 0.0), args.resolution, args.time_budget, args.seed,
        args.mesh)


def feedback_line(feedback) -> str:
    """The progress line of a PlanGrasp feedback."""
    return (f'generation {feedback.generation}: {feedback.evaluations} evaluations, best cost '
            f'{feedback.best_cost:.4f} m, coverage {feedback.best_coverage:.2f}')


class ProgressLine:
    """Feedback as one line rewritten in place on a terminal; a line each otherwise."""

    def __init__(self, stream=None):
        """stream: where the lines go (stdout)."""
        self._stream = sys.stdout if stream is None else stream
        self._tty = bool(getattr(self._stream, 'isatty', lambda: False)())
        self._open = False

    def show(self, text: str) -> None:
        """Show text as the current progress."""
        if self._tty:
            # \r back to the line's start, \x1b[K clears what a longer line left
            self._stream.write(f'\r{text}\x1b[K')
            self._open = True
        else:
            self._stream.write(text + '\n')
        self._stream.flush()

    def end(self) -> None:
        """End the progress line, so that what follows starts on a line of its own."""
        if self._open:
            self._stream.write('\n')
            self._stream.flush()
            self._open = False


def main(argv=None):
    """Send the goal, print progress and the result; exit 0 on SUCCESS."""
    args = parse(sys.argv[1:] if argv is None else argv)
    try:
        goal = build_goal(args)
    except ValueError as error:
        print(f'plan_client: {error}', file=sys.stderr)
        return 2
    rclpy.init()
    node = Node('plan_client')
    client = ActionClient(node, PlanGrasp, '/plan_grasp')
    try:
        if not client.wait_for_server(timeout_sec=10.0):
            print('plan_client: /plan_grasp not available', file=sys.stderr)
            return 1

        progress = ProgressLine()
        sent = client.send_goal_async(
            goal, feedback_callback=lambda msg: progress.show(feedback_line(msg.feedback)))
        rclpy.spin_until_future_complete(node, sent, timeout_sec=args.timeout)
        handle = sent.result()
        if handle is None or not handle.accepted:
            print('plan_client: goal rejected (see the planner log for the reason)',
                  file=sys.stderr)
            return 1
        done = handle.get_result_async()
        rclpy.spin_until_future_complete(node, done, timeout_sec=args.timeout)
        progress.end()
        if done.result() is None:
            print('plan_client: no result in time', file=sys.stderr)
            return 1
        result = done.result().result
        print(f'result {result.error_code}: {result.error_msg}; coverage '
              f'{result.piope_coverage:.2f}, mean error '
              f'{1000 * result.mean_grasp_point_error:.1f} mm, {result.evaluations} '
              f'evaluations, {result.planning_time:.2f} s, from_cache={result.from_cache}')
        for name, t0, a, b in zip(result.finger_names, result.theta0, result.alpha,
                                  result.beta):
            print(f'  {name}: theta0 {t0:.3f} rad, alpha {a:.4f} m, beta {b:.3f} rad')
        return 0 if result.error_code == PlanGrasp.Result.SUCCESS else 1
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
