"""Test-only: one of the project's nodes with a fault injected into one of its callbacks.

  injected_fault_node.py MODULE CLASS METHOD MODE [--ros-args ...]

MODULE's CLASS gets METHOD replaced before the node is built, so that its first call
raises: MODE ``once`` an IndexError('injected fault'), later calls running as usual;
MODE ``fatal`` a FatalNodeError('injected fatal fault'). Then MODULE's main() runs.
"""

import importlib
import sys

from icub_node_runner import FatalNodeError


def main():
    module_name, class_name, method_name, mode = sys.argv[1:5]
    module = importlib.import_module(module_name)
    node_class = getattr(module, class_name)
    original = getattr(node_class, method_name)
    fired = []

    def faulty(self, *args, **kwargs):
        if not fired:
            fired.append(True)
            if mode == 'fatal':
                raise FatalNodeError('injected fatal fault')
            raise IndexError('injected fault')
        return original(self, *args, **kwargs)

    setattr(node_class, method_name, faulty)
    module.main([sys.argv[0]] + sys.argv[5:])


if __name__ == '__main__':
    main()
