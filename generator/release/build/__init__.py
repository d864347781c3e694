"""Building a release: simulate the episodes (locally or on Ray), write the tables, triggers and snapshots.

:mod:`~generator.release.build.writer` is the orchestrator (:func:`generator.release.build_release`
calls it); the other modules are its steps: chunked simulation (``simulate``), where chunks run
(``executors``, ``ray_executor``), the files and their manifest entries (``files``, ``tables``,
``triggers``), the scratch spill and memory trimming that keep a large build flat (``scratch``,
``memory``), and the scripted stand-in for the recorder that tests and benchmarks use (``scripted``).
"""
