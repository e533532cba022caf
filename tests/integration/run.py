"""python tests/integration/run.py [--skips FILE] UNITTEST-ARGS...: `python -m unittest
UNITTEST-ARGS` (discover, module names, -v, ...) that also writes every skipped test, with its
reason, to FILE (one JSON object a line: suite, test, reason), for the skip list at the end of
`make test` and the check of .ci/run (tools/test-skips, docs/reliability.md section 4).
FILE is written when the run ends, also when tests fail; without --skips nothing is written."""
import json
import os
import sys
import unittest


def main(argv):
    path, suite = None, 'integration'
    while argv and argv[0] in ('--skips', '--suite'):
        if len(argv) < 2:
            sys.exit(f'run.py: {argv[0]} needs a value')
        if argv[0] == '--skips':
            path = argv[1]
        else:
            suite = argv[1]
        argv = argv[2:]
    skipped = []

    class Result(unittest.TextTestResult):
        def addSkip(self, test, reason):
            super().addSkip(test, reason)
            skipped.append({'suite': suite, 'test': test.id(), 'reason': reason})

    class Runner(unittest.TextTestRunner):
        resultclass = Result

    try:
        unittest.main(module=None, argv=['python -m unittest', *argv], testRunner=Runner)
    finally:
        if path:
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            with open(path, 'w') as fh:
                for s in skipped:
                    fh.write(json.dumps(s) + '\n')


if __name__ == '__main__':
    main(sys.argv[1:])
