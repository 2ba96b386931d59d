"""Shared bits of the deploy tests: the service harness (tests/service/harness.py), the
repository's paths, and a tiny checker for static files."""

import os
import sys

SRC = os.environ.get("PERCH_SRC") or os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(SRC, "tests", "service"))

import harness  # noqa: E402  (needs the path above)

DEPLOY = os.path.join(SRC, "deploy")


def run_checks(name, checks):
    """Runs check functions (each raises harness.Failure); prints ok/FAIL; exits 1 on failure."""
    failed = 0
    for fn in checks:
        try:
            fn()
            print(f"ok   {fn.__name__}")
        except Exception as e:  # noqa: BLE001 - report every failing check
            failed += 1
            print(f"FAIL {fn.__name__}: {e}", file=sys.stderr)
    print(f"{'PASS' if not failed else 'FAIL'} {name}")
    sys.exit(1 if failed else 0)


def expect_failure(what, fn, *args):
    """A checker must reject a deliberately broken input: proves the check can fail."""
    try:
        fn(*args)
    except harness.Failure:
        return
    raise harness.Failure(f"the check accepted a broken input: {what}")
