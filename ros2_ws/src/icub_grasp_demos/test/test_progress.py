import io

from icub_grasp_demos.progress import JobProgress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_no_terminal_means_plain_lines_only():
    stream, out = io.StringIO(), io.StringIO()
    progress = JobProgress(3, 'experiment_a', stream=stream, out=out)
    for index in range(3):
        progress.line(f'trial {index}: ok')
        progress.advance()
    progress.close()
    assert progress.bar is None
    assert out.getvalue() == 'trial 0: ok\ntrial 1: ok\ntrial 2: ok\n'
    assert stream.getvalue() == ''


def test_a_terminal_gets_a_bar_with_eta_and_the_lines_beside_it():
    stream, out = Terminal(), io.StringIO()
    progress = JobProgress(4, 'experiment_a', stream=stream, out=out)
    progress.line('trial 0: ok')
    progress.advance()
    progress.close()
    assert progress.bar is not None
    assert 'trial 0: ok\n' in out.getvalue()
    drawn = stream.getvalue()
    assert 'experiment_a' in drawn and '1/4' in drawn and '<' in drawn   # elapsed<remaining


def test_an_unknown_total_counts_without_eta():
    stream = Terminal()
    progress = JobProgress(None, 'experiment_b cube planned', unit='offset', stream=stream,
                           out=io.StringIO())
    progress.advance(5)
    progress.close()
    assert '5offset' in stream.getvalue().replace(' ', '')
