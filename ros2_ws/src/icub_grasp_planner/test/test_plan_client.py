import io
from types import SimpleNamespace

from icub_grasp_planner.plan_client import feedback_line, ProgressLine

FEEDBACK = [SimpleNamespace(generation=g, evaluations=8 * g, best_cost=0.01 / g,
                            best_coverage=0.5 + 0.1 * g) for g in (1, 2, 3)]


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_feedback_line_names_generation_coverage_and_cost():
    assert feedback_line(FEEDBACK[1]) == ('generation 2: 16 evaluations, best cost 0.0050 m, '
                                          'coverage 0.70')


def test_on_a_terminal_the_line_is_rewritten_in_place():
    stream = Terminal()
    progress = ProgressLine(stream)
    for feedback in FEEDBACK:
        progress.show(feedback_line(feedback))
    progress.end()
    progress.end()
    text = stream.getvalue()
    assert text.count('\r') == 3 and text.count('\n') == 1 and text.endswith('0.80\x1b[K\n')


def test_elsewhere_each_feedback_is_a_line():
    stream = io.StringIO()
    progress = ProgressLine(stream)
    for feedback in FEEDBACK:
        progress.show(feedback_line(feedback))
    progress.end()
    assert stream.getvalue().splitlines() == [feedback_line(f) for f in FEEDBACK]
