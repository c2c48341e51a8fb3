"""Count the work a call does (calls of a function), where a test must not time it."""
import sys
import threading


def calls_of(function, action):
    """Run action(); return how often `function` was called meanwhile (any thread), its result."""
    code = function.__code__
    count = [0]

    def profile(frame, event, arg):
        if event == 'call' and frame.f_code is code:
            count[0] += 1
    threading.setprofile(profile)
    sys.setprofile(profile)
    try:
        result = action()
    finally:
        sys.setprofile(None)
        threading.setprofile(None)
    return count[0], result
