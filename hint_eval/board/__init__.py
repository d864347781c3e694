"""The hidden-label board: ``hint-eval serve``, ``team``, ``submit`` and ``board`` (docs/design.md section 12).

Modules, one job each:

- :mod:`~hint_eval.board.db`: the SQL tables (SQLAlchemy 2.x) and the engine for a SQLite or PostgreSQL URL;
- :mod:`~hint_eval.board.auth`: team tokens (stored hashed, compared in constant time) and team admin;
- :mod:`~hint_eval.board.storage`: uploads and results on disk, atomic writes, server-chosen names;
- :mod:`~hint_eval.board.upload`: the streaming multipart reader that enforces the size limit and the form's shape;
- :mod:`~hint_eval.board.admission`: one upload per team in flight, the storage quota;
- :mod:`~hint_eval.board.redact`: the server's paths out of what a team sees;
- :mod:`~hint_eval.board.split`: the public and private halves of the test episodes (HMAC with the board secret);
- :mod:`~hint_eval.board.jobs`: validation and scoring of one submission (runs in a job process);
- :mod:`~hint_eval.board.isolation`: one process per job, under a memory and a wall-clock limit;
- :mod:`~hint_eval.board.worker`: the queue: claims submissions, runs each job in its process, records results;
- :mod:`~hint_eval.board.standings`: the board's JSON and HTML page (the ``hint-eval leaderboard`` renderer);
- :mod:`~hint_eval.board.baselines`: ``board add-baselines``, the reference submissions as marked rows;
- :mod:`~hint_eval.board.queries`: the SQL the API runs (submissions of a team, the daily count, health);
- :mod:`~hint_eval.board.deps`: the handlers' dependencies (the board's state, the calling team);
- :mod:`~hint_eval.board.routes`: the endpoints, module-level handlers on one APIRouter;
- :mod:`~hint_eval.board.app`: the FastAPI app, its error answers and life cycle;
- :mod:`~hint_eval.board.client`: ``hint-eval submit`` (progress bar, retries, ``--wait``).

Nothing here is imported by ``import hint_eval``; the board's dependencies are the optional
extra ``board`` (``pip install 'hint-bench[board]'``).
"""
