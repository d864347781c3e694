"""The shortcut audit (docs/design.md section 11): probe features, probes, reading a release, the build gate.

``features`` < ``probes`` < ``folder`` < ``gate``: the probes' inputs, the probes and their
bootstrap, reading a release folder into them, and the gate the release build runs before it
writes a manifest. ``hint-data audit`` imports ``probes`` and ``folder`` lazily, so a finished
release's audit is the same computation as its build's gate.
"""
