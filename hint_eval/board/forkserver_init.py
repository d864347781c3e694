"""Imported first, and only, by the board's fork server (:data:`hint_eval.board.worker.PRELOAD`).

A stop signal sent to the board's whole process group (Ctrl-C in a terminal, ``systemctl stop``)
reaches the fork server and the job processes as well as the server. They ignore it: the server
stops its jobs itself and gives their attempts back, where a job killed by the signal would look
like a crash and spend one of its attempts. When the server is gone, the fork server exits (its
pipe to the server closes) and the jobs with it (``PR_SET_PDEATHSIG``).
"""

import signal

signal.signal(signal.SIGTERM, signal.SIG_IGN)
signal.signal(signal.SIGINT, signal.SIG_IGN)
