"""Start ``descent_estimator``'s ``main()`` and stop it with SIGINT, again and again, in one process.

Used by ``test_nodes_stop.py``: a node process costs seconds to start (imports, numba), a cycle in
one process a fraction of one, so that a hundred stops at different moments fit in a test. Each
cycle waits until rclpy is initialised, then sends SIGINT to this process after a delay (cycle i:
``(i % steps) / steps * max_delay`` s, 0 included: during construction and the warm-up, before
and after the subscriptions exist, while messages arrive); ``main()`` must return 0 every time.
Writes ``{"codes": [...], "errors": [...]}`` as JSON to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import time
import traceback


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=100)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--max-delay", type=float, default=1.5)
    ap.add_argument("--out", required=True)
    args, ros_args = ap.parse_known_args()

    from rclpy.utilities import ok

    from parachute_ros.ros.descent_estimator import main as node_main

    codes: list[int | None] = []
    errors: list[str] = []
    for i in range(args.cycles):
        delay = (i % args.steps) / args.steps * args.max_delay
        done = threading.Event()

        def fire(delay: float = delay, done: threading.Event = done) -> None:
            while not ok() and not done.is_set():
                time.sleep(0.001)
            if not done.wait(delay):
                os.kill(os.getpid(), signal.SIGINT)

        sender = threading.Thread(target=fire, daemon=True)
        sender.start()
        try:
            codes.append(node_main(["descent_estimator", *ros_args]))
        except BaseException as err:  # what a process would have died of
            codes.append(None)
            errors.append(f"cycle {i} (delay {delay:.3f} s): " + "".join(traceback.format_exception(err)))
        done.set()
        sender.join()
    with open(args.out, "w") as f:
        json.dump({"codes": codes, "errors": errors}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
