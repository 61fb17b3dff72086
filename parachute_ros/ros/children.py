"""A child process of the launcher (:mod:`.launcher`): its own session, output forwarded by line.

The child runs in a new session, so that a terminal's Ctrl-C reaches only the launcher, which
orders the shutdown; each line it prints is kept (``lines``) and, unless ``quiet`` (then only the
lines that mention an error), printed with a ``[name]`` prefix above the live status line.
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading

from parachute_ros.ros.live_status import StatusLine


class Child:
    def __init__(self, name: str, argv: list[str], out: StatusLine, *, quiet: bool) -> None:
        self.name = name
        self.argv = argv
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     bufsize=1, start_new_session=True, env=os.environ.copy())
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._pump, args=(out, quiet), daemon=True)
        self._thread.start()

    def _pump(self, out: StatusLine, quiet: bool) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))
            if not quiet or "error" in line.lower():
                out.print_line(f"[{self.name}] {line.rstrip()}")

    def running(self) -> bool:
        return self.proc.poll() is None

    def stop(self, grace_s: float, *, interrupted: bool = False) -> int:
        """SIGINT (unless ``interrupted``: already sent; a second one would hit the default
        handler during the child's shutdown), then SIGTERM after ``grace_s``, then SIGKILL;
        returns the exit status."""
        for sig, wait_s in ((signal.SIGINT, grace_s), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            if self.proc.poll() is not None:
                break
            try:
                if not (interrupted and sig == signal.SIGINT):
                    self.proc.send_signal(sig)
                self.proc.wait(timeout=wait_s)
            except subprocess.TimeoutExpired:
                continue
            except ProcessLookupError:
                break
        code = self.proc.wait()
        self._thread.join(timeout=2.0)
        return code
